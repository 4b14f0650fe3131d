graph: &id001
  alpha: 0.5
  beta: 0.5
  distance: t0
  per_regime: true
  regime_table:
  - - 0.5
    - 0.5
  - - 0.5
    - 0.5
  - - 0.5
    - 0.5
  scale: median_nn
  schedule:
    eta: 0.98
    init: empty
    iterations: 300
    t0: 1.0
  self_loops: true
  varphi: 3.0
lr: 0.001
model: swift
model_config: &id002
  decoder_fusion: attention
  dynamic_encoder: true
  e_op: precomputed
  flow_regime_encoder: true
  fusion: concat
  graph: learned
  hidden: 64
  hybrid_decoder: true
  interaction_layers: 2
  interaction_loss_on: e_le
  modes: 6
  pairwise: false
  static_encoder: true
protocol: highway
run_config:
  data:
    batch_size: 32
    num_workers: 0
    options:
      calibration: null
      minutes: 8
    raw: null
    root: benchmarks/records/training_throughput/retrained/accuracy/sim/dataset
    seed: 0
    source: sim
    train_fraction: 1.0
    window:
      stride_sec: 2.0
  graph: *id001
  model:
    config: *id002
    init_from: null
    name: swift
  optim:
    lr: 0.001
    schedule: plateau
    warmup: 0.1
    weight_decay: 0.01
  protocol: highway
  regimes:
    ovm: null
  seed: 0
  trainer:
    accelerator: auto
    checkpoint_every_n_steps: null
    devices: 1
    gradient_clip_val: 1.0
    limit_train_batches: null
    limit_val_batches: null
    max_epochs: 60
    max_time: 00:00:30:00
    num_nodes: 1
    patience: 6
    precision: 32-true
    progress_bar: true
    threads: null
schedule: plateau
warmup: 0.1
weight_decay: 0.01
