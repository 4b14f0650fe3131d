# SWIFT without the small-world interaction network (SWIFT*): a radius graph instead of the learned one.
# swift-pyg train --config configs/sim.yaml --config configs/models/swift_without_swin.yaml --out runs/no_swin
model:
  name: swift
  config: {ablations: {graph: radius}}
