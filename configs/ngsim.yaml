# SWIFT on raw NGSIM files (US-101 / I-80 trajectory .txt or the portal's CSV), the paper's highway protocol:
# 3 s history, 5 s future at 5 Hz, map-free, RMSE at 1-5 s, loss weights 1.0 / 0.5 / 0.5.
# swift-pyg train --config configs/ngsim.yaml --out runs/ngsim data.raw=../shared/data/ngsim/us101
seed: 0
data:
  source: ngsim
  raw: null                   # the folder of raw files: set data.raw=DIR
  root: data/ngsim
  window: {hz: 5.0, hist_sec: 3.0, fut_sec: 5.0, stride_sec: 1.0}
  per_regime_graph: true
  varphi: 3.0
  batch_size: 32
model:
  name: swift
  config:
    hidden: 64
    modes: 6
    protocol: ngsim
    loss_weights: [1.0, 0.5, 0.5]
optim: {lr: 0.001, weight_decay: 0.01, warmup: 0.1}
trainer:
  max_epochs: 30
  patience: 5
  gradient_clip_val: 1.0
