# SWIFT on highD (XX_tracks.csv with XX_tracksMeta.csv and XX_recordingMeta.csv, both driving directions), the
# highway protocol (the 25 Hz recordings resampled to 5 Hz).
#   swift-pyg train --config highd --out runs/highd data.raw=highD/data
data:
  source: highd
  raw: null                   # the folder holding the XX_*.csv files: data.raw=DIR
