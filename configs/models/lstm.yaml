# The LSTM encoder-decoder baseline, layered over a dataset's configuration:
# swift-pyg train --config configs/sim.yaml --config configs/models/lstm.yaml --out runs/lstm
model:
  name: lstm
  config: {hidden: 64}
