# SWIFT without the Flow Regime Encoder: fixed alpha, beta (graph.alpha, graph.beta) and gamma.
# swift-pyg train --config sim --config swift_without_fre --out runs/no_fre
model:
  name: swift
  config: {ablations: {flow_regime_encoder: false}}
