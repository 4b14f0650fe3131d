# SWIFT on nuScenes (extra nuscenes): the prediction challenge's windows, 2 Hz, 2 s history, 6 s future,
# minADE_5, minADE_1, minFDE_1; losses L_ADE + L_NLL, weights 1.0 / 0.3 / 0.3; lanes from the map expansion.
#   swift-pyg train --config nuscenes --out runs/nusc data.raw=DIR
data:
  source: nuscenes
  raw: null                   # the nuScenes dataroot: data.raw=DIR
  options: {version: v1.0-trainval}
model:
  config:
    architecture: {use_map: true}
