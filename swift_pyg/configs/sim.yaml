# SWIFT on the built-in simulator's traffic (free, synchronized and congested scenarios), the highway protocol
# (5 Hz, 3 s history, 5 s future, RMSE at 1-5 s). Every key not named here keeps its default
# (`swift-pyg config sim` prints the whole configuration).
#   swift-pyg train --config sim --out runs/sim [key.sub=value ...]
data:
  source: sim
  options: {minutes: 10.0, drivers: us101}  # minutes per regime scenario; drivers fitted to US-101 (null: uncalibrated)
