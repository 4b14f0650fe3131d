# SWIFT on CommonRoad scenario XML files (obstacles with their trajectories, lanelets as the map), the highway
# protocol.
#   swift-pyg train --config commonroad --out runs/commonroad data.raw=DIR
data:
  source: commonroad
  raw: null                   # the folder of scenario .xml files: data.raw=DIR
