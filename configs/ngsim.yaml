# SWIFT on raw NGSIM files (US-101 / I-80 trajectory .txt or the portal's CSV), the paper's highway protocol:
# 3 s history, 5 s future at 5 Hz, map-free, RMSE at 1-5 s, loss weights 1.0 / 0.5 / 0.5.
# swift-pyg train --config configs/ngsim.yaml --out runs/ngsim data.raw=../shared/data/ngsim/us101
seed: 0
protocol: highway
data:
  source: ngsim
  raw: null                   # the folder of raw files: set data.raw=DIR
  root: data/ngsim
  window: {stride_sec: 1.0}
  batch_size: 32
graph: {per_regime: true}   # the SmallWorldSpec of E_op; e.g. graph.varphi=2 (the varphi ablation)
model:
  name: swift
  config:                     # SWIFTConfig's groups: architecture, ablations, loss
    architecture: {hidden: 64, modes: 6}
    loss: {interaction_loss_on: e_le}  # L_c on the thresholded E_le (paper); probability: before the threshold
optim: {lr: 0.001, weight_decay: 0.01, warmup: 0.1}
trainer:
  max_epochs: 30
  patience: 5
  gradient_clip_val: 1.0
