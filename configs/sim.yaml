# SWIFT on the built-in simulator's traffic (free, synchronized and congested scenarios).
# swift-pyg train --config configs/sim.yaml --out runs/sim [key.sub=value ...]
seed: 0
protocol: highway           # 5 Hz, 3 s history, 5 s future, RMSE at 1-5 s; losses L_MSE + L_NLL
data:
  source: sim
  root: data/sim
  options: {minutes: 10.0, drivers: us101}  # minutes per regime scenario; the driver calibration fitted to US-101 (null: none)
  window: {stride_sec: 1.0}
  batch_size: 32
graph:                      # the SmallWorldSpec of E_op, the learned graph's target
  per_regime: true          # alpha, beta of each scene's regime (graph.regime_table)
  # varphi, distance, scale, schedule {t0, eta, iterations, init}, self_loops: SmallWorldSpec's defaults
model:
  name: swift
  config:                       # SWIFTConfig's groups (swift_pyg.models.SWIFTArchitecture, ...)
    architecture:
      hidden: 64
      modes: 6
      interaction_layers: 2
      fusion: concat            # f_Theta over the three interaction channels
      decoder_fusion: attention # the paper's fusion ablation: attention / concat / add
    ablations:
      pairwise: false           # true: without IR
      static_encoder: true      # false: without SE
      dynamic_encoder: true     # false: without DE
      hybrid_decoder: true      # false: without the hybrid decoder
      flow_regime_encoder: true # false: fixed alpha, beta (graph.alpha, graph.beta) and gamma (without FRE)
      graph: learned            # radius: without SWIN (SWIFT*)
    loss:
      e_op: precomputed         # or online (the annealer inside training, with the graph spec)
      interaction_loss_on: e_le # L_c on the thresholded E_le (paper); probability: on E_le before the threshold
optim: {lr: 0.001, weight_decay: 0.01, warmup: 0.1}
trainer:
  max_epochs: 30
  patience: 5
  gradient_clip_val: 1.0
  devices: 1
