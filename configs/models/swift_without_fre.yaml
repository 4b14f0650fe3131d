# SWIFT without the Flow Regime Encoder: fixed alpha, beta (graph.alpha, graph.beta) and gamma.
# swift-pyg train --config configs/sim.yaml --config configs/models/swift_without_fre.yaml --out runs/no_fre
model:
  name: swift
  config: {ablations: {flow_regime_encoder: false}}
