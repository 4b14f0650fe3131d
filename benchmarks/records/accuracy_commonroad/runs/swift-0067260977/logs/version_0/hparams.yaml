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
  ablations:
    pairwise: true
protocol: highway
run_config:
  data:
    batch_size: 32
    num_workers: 0
    options: {}
    raw: ../shared/data/commonroad/US101
    rebuild: false
    root: /work/runs/mech_commonroad/data/base
    seed: 1
    source: commonroad
    train_fraction: 1.0
    window:
      neighbour_range: 100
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
  protocol: null
  regimes:
    ovm: null
  seed: 0
  trainer:
    accelerator: auto
    devices: 1
    gradient_clip_val: 1.0
    limit_train_batches: null
    limit_val_batches: null
    max_epochs: 60
    max_time: 00:01:00:00
    num_nodes: 1
    patience: 6
    precision: 32-true
    progress_bar: true
    tensorboard: false
    threads: null
schedule: plateau
warmup: 0.1
weight_decay: 0.01
