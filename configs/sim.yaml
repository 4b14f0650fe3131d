# SWIFT on the built-in simulator's traffic (free, synchronized and congested scenarios).
# swift-pyg train --config configs/sim.yaml --out runs/sim [key.sub=value ...]
seed: 0
data:
  source: sim
  root: data/sim
  minutes: 10.0
  window: {hz: 5.0, hist_sec: 3.0, fut_sec: 5.0, stride_sec: 1.0}
  per_regime_graph: true
  varphi: 3.0
  batch_size: 32
model:
  name: swift
  config:
    hidden: 64
    modes: 6
    interaction_layers: 2
    fusion: concat            # f_Theta over the three interaction channels
    decoder_fusion: attention # the paper's fusion ablation: attention / concat / add
    pairwise: false           # true: without IR
    static_encoder: true      # false: without SE
    dynamic_encoder: true     # false: without DE
    hybrid_decoder: true      # false: without the hybrid decoder
    flow_regime_encoder: true # false: fixed alpha, beta, gamma (without FRE)
    graph: learned            # radius: without SWIN (SWIFT*)
    e_op: precomputed         # or online (the annealer inside training, varphi below)
    varphi: 3.0
    protocol: ngsim           # highway losses: L_MSE + L_NLL
    loss_weights: [1.0, 0.5, 0.5]
optim: {lr: 0.001, weight_decay: 0.01, warmup: 0.1}
trainer:
  max_epochs: 30
  patience: 5
  gradient_clip_val: 1.0
  devices: 1
