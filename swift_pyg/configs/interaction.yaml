# SWIFT on the INTERACTION dataset (recorded_trackfiles/<scenario>/vehicle_tracks_NNN.csv, maps/<scenario>.osm):
# its prediction challenge's protocol (10 Hz, 1 s history, 3 s future, K = 6), scenes of every agent within 50 m
# of the target (roundabouts and intersections have no road axis).
#   swift-pyg train --config interaction --out runs/interaction data.raw=DIR
data:
  source: interaction
  raw: null                   # the folder holding recorded_trackfiles/ and maps/: data.raw=DIR
