# SWIFT on SUMO's runs of the three regime scenarios (extra sumo: pip install 'swift_pyg[sumo]'), highway protocol.
#   swift-pyg train --config sumo --out runs/sumo
data:
  source: sumo
  options: {minutes: 10.0}
