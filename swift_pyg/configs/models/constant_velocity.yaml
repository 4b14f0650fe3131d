# Constant velocity (no parameters), layered over a dataset's configuration, e.g. for swift-pyg predict / plot:
# swift-pyg plot --config ngsim --config constant_velocity data.raw=DIR
model:
  name: constant_velocity
  config: {}
