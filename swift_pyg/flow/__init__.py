"""Traffic-flow theory: optimal-velocity model, linear stability, scene statistics, regime labels."""

from .ovm import OptimalVelocityModel
from .ring import ring_road
from .statistics import REGIMES, STAT_NAMES, classify_regime, data_statistics, scene_statistics
from .transforms import FlowRegimeLabel

__all__ = [
    "FlowRegimeLabel",
    "OptimalVelocityModel",
    "REGIMES",
    "STAT_NAMES",
    "classify_regime",
    "data_statistics",
    "ring_road",
    "scene_statistics",
]
