"""Traffic-flow theory: optimal-velocity model, linear stability, scene statistics, regime labels."""

from .ovm import OptimalVelocityModel
from .ring import ring_road
from .statistics import (
    REGIMES,
    SPACING_SOURCES,
    STAT_NAMES,
    classify_regime,
    data_statistics,
    scene_statistics,
    spacing_sources,
)
from .transforms import FlowRegimeLabel

__all__ = [
    "FlowRegimeLabel",
    "OptimalVelocityModel",
    "REGIMES",
    "SPACING_SOURCES",
    "STAT_NAMES",
    "classify_regime",
    "data_statistics",
    "ring_road",
    "scene_statistics",
    "spacing_sources",
]
