# SWIFT as the paper writes it where the package's defaults depart from it (docs/usage.md, "SWIFT as the paper
# writes it"): every pair of a scene a candidate of the learned graph (the default: each agent's 16 nearest),
# the straight-through estimator over every candidate (the default: through the kept edges), and E_op weighted
# by the midpoints of the paper's per-regime ranges (the default: neutral, alpha = beta = 0.5).
# swift-pyg train --config sim --config swift_paper --out runs/paper
model:
  name: swift
  config: {architecture: {candidates: null, straight_through: every}}
graph: {regime_table: paper}
