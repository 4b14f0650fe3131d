# The LSTM encoder-decoder baseline, layered over a dataset's configuration:
# swift-pyg train --config sim --config lstm --out runs/lstm
model:
  name: lstm
  config: {hidden: 64}
