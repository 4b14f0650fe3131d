# Constant velocity (no parameters), layered over a dataset's configuration, e.g. for swift-pyg predict / plot:
# swift-pyg plot --config configs/ngsim.yaml --config configs/models/constant_velocity.yaml data.raw=DIR
model:
  name: constant_velocity
  config: {}
