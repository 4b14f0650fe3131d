# SWIFT without the small-world interaction network (SWIFT*): a radius graph instead of the learned one.
# swift-pyg train --config sim --config swift_without_swin --out runs/no_swin
model:
  name: swift
  config: {ablations: {graph: radius}}
