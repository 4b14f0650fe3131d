# An MLP on each agent's history and the states of its 8 nearest agents at t0 (how much the neighbours can give):
# swift-pyg train --config sim --config mlp_neighbours --out runs/mlp_neighbours
model:
  name: mlp
  config: {neighbours: 8, hidden: 256}
