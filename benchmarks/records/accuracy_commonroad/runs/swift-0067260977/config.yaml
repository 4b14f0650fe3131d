seed: 0
protocol: null
data:
  source: commonroad
  raw: ../shared/data/commonroad/US101
  root: /work/runs/mech_commonroad/data/base
  options: {}
  window:
    neighbour_range: 100
  batch_size: 32
  num_workers: 0
  seed: 1
  train_fraction: 1.0
  rebuild: false
regimes:
  ovm: null
graph:
  alpha: 0.5
  beta: 0.5
  per_regime: true
  regime_table:
  - - 0.5
    - 0.5
  - - 0.5
    - 0.5
  - - 0.5
    - 0.5
  varphi: 3.0
  distance: t0
  scale: median_nn
  schedule:
    t0: 1.0
    eta: 0.98
    iterations: 300
    init: empty
  self_loops: true
model:
  name: swift
  config:
    ablations:
      pairwise: true
  init_from: null
optim:
  lr: 0.001
  weight_decay: 0.01
  warmup: 0.1
  schedule: plateau
trainer:
  max_epochs: 60
  max_time: 00:01:00:00
  accelerator: auto
  devices: 1
  num_nodes: 1
  gradient_clip_val: 1.0
  precision: 32-true
  patience: 6
  limit_train_batches: null
  limit_val_batches: null
  progress_bar: true
  threads: null
  tensorboard: false
