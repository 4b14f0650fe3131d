seed: 1
protocol: highway
data:
  source: sim
  raw: null
  root: benchmarks/records/training_throughput/retrained/accuracy/sim/dataset
  options:
    minutes: 8
    calibration: null
  window:
    stride_sec: 2.0
  batch_size: 32
  num_workers: 0
  seed: 0
  train_fraction: 1.0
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
    hidden: 64
    modes: 6
    interaction_layers: 2
    fusion: concat
    decoder_fusion: attention
    pairwise: false
    static_encoder: true
    dynamic_encoder: true
    hybrid_decoder: true
    flow_regime_encoder: true
    graph: learned
    e_op: precomputed
    interaction_loss_on: e_le
  init_from: null
optim:
  lr: 0.001
  weight_decay: 0.01
  warmup: 0.1
  schedule: plateau
trainer:
  max_epochs: 60
  max_time: 00:00:30:00
  accelerator: auto
  devices: 1
  num_nodes: 1
  gradient_clip_val: 1.0
  precision: 32-true
  patience: 6
  limit_train_batches: null
  limit_val_batches: null
  checkpoint_every_n_steps: null
  progress_bar: true
  threads: null
