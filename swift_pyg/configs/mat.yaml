# SWIFT on the CS-LSTM preprocessed NGSIM / highD files (TrainSet.mat, ValSet.mat, TestSet.mat: their own
# splits; extra mat), the highway protocol.
#   swift-pyg train --config mat --out runs/mat data.raw=DIR
data:
  source: mat
  raw: null                   # the folder of the three .mat files: data.raw=DIR
  # options: {units: metres} for the highD files (the default, feet, is NGSIM's); hz: their rate (default 10)
