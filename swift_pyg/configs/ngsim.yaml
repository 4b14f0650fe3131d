# SWIFT on raw NGSIM files (US-101 / I-80 trajectories-*.txt, or the data portal's CSV), the paper's highway
# protocol: 3 s history, 5 s future at 5 Hz, map-free, RMSE at 1-5 s, loss weights 1.0 / 0.5 / 0.5.
#   swift-pyg train --config ngsim --out runs/ngsim data.raw=DIR
data:
  source: ngsim
  raw: null                   # the folder of raw files: data.raw=DIR
