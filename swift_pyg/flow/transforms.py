"""PyG transform storing each scene's flow statistics and regime label."""

from __future__ import annotations

from torch_geometric.data import Data
from torch_geometric.transforms import BaseTransform

from ..batching import batch_of
from .ovm import OptimalVelocityModel
from .statistics import LANE_WIDTH, STATISTICS_FIELDS, classify_regime, data_statistics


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

    def apply_batched(self, data_list: list[Data], batch_size: int = 1024) -> list[Data]:
        """:meth:`forward` on every scene of ``data_list``, the statistics of ``batch_size`` scenes at a time (each
        scene's are its own: the same values as one at a time)."""
        for start in range(0, len(data_list), batch_size):
            chunk = data_list[start : start + batch_size]
            stats = data_statistics(batch_of(chunk, STATISTICS_FIELDS), self.lane_width)
            regimes = classify_regime(stats, self.model)
            for data, own, regime in zip(chunk, stats, regimes, strict=True):
                data.flow_stats, data.regime = own.unsqueeze(0), regime.unsqueeze(0)
        return data_list

    def __repr__(self) -> str:  # every setting: the repr keys the dataset cache
        return f"{type(self).__name__}({self.model}, lane_width={self.lane_width})"
