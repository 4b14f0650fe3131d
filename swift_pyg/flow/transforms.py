"""PyG transform storing each scene's flow statistics and regime label."""

from __future__ import annotations

from torch_geometric.data import Data
from torch_geometric.transforms import BaseTransform

from .ovm import OptimalVelocityModel
from .statistics import LANE_WIDTH, classify_regime, data_statistics


class FlowRegimeLabel(BaseTransform):
    """Add ``regime`` ``[1]`` (0 free, 1 synchronized, 2 congested) and ``flow_stats`` ``[1, F]``
    (:data:`~swift_pyg.flow.statistics.STAT_NAMES`) to a scene; use it as a ``pre_transform``.

    Args:
        model: the OVM whose stability criterion separates the regimes.
        lane_width: lane width (m) for assigning agents to lanes.
    """

    def __init__(self, model: OptimalVelocityModel = OptimalVelocityModel(), lane_width: float = LANE_WIDTH):
        self.model, self.lane_width = model, lane_width

    def forward(self, data: Data) -> Data:
        stats = data_statistics(data, self.lane_width)
        data.flow_stats = stats
        data.regime = classify_regime(stats, self.model)
        return data

    def __repr__(self) -> str:
        return f"{type(self).__name__}({self.model})"
