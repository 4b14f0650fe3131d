# An MLP on each agent's own history (how much the history alone predicts), layered over a dataset's configuration:
# swift-pyg train --config sim --config mlp --out runs/mlp
model:
  name: mlp
  config: {neighbours: 0, hidden: 256}
