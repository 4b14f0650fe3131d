# SWIFT on nuScenes (extra nuscenes): the prediction challenge's windows, 2 Hz, 2 s history, 6 s future,
# minADE_5, minADE_1, minFDE_1; losses L_ADE + L_NLL, weights 1.0 / 0.3 / 0.3; lanes from the map expansion.
# swift-pyg train --config configs/nuscenes.yaml --out runs/nusc data.raw=/data/nuscenes
seed: 0
protocol: nuscenes
data:
  source: nuscenes
  raw: null                   # the nuScenes dataroot: set data.raw=DIR
  root: data/nuscenes
  options: {version: v1.0-trainval}
  batch_size: 32
graph: {per_regime: true}
model:
  name: swift
  config:                     # SWIFTConfig's groups: architecture, ablations, loss
    architecture: {hidden: 64, modes: 6, use_map: true}
    loss: {interaction_loss_on: e_le}  # L_c on the thresholded E_le (paper); probability: before the threshold
optim: {lr: 0.001, weight_decay: 0.01, warmup: 0.1}
trainer:
  max_epochs: 30
  patience: 5
  gradient_clip_val: 1.0
