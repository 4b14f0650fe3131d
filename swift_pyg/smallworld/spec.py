r"""The small-world graph settings: one frozen :class:`SmallWorldSpec` that everything building E_op reads.

The dataset pre-transform (:class:`~.graph.SmallWorldGraph`), SWIFT's online E_op and the length scale of its
learned graph, the graph report, the configurations' ``graph:`` section and the command line all take their
values from here, and a checkpoint carries the spec it was trained with.

Defaults where the paper is silent: the weights of free flow, the regime of most highway scenes, are the
middle of the paper's optimal ranges (tab:flowadapt: free [0.4-0.5] / [0.5-0.6], synchronized
[0.7-0.8] / [0.7-0.8], congested [0.8-0.9] / [0.4-0.5]); :math:`\varphi = 3` as in the paper;
distances at t0 divided by each scene's median nearest-neighbour distance (see :mod:`.distance`).
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field

import torch
from torch import Tensor

from .anneal import AnnealSchedule
from .distance import DISTANCES, scene_distances

#: (alpha, beta) per flow regime (free, synchronized, congested): the midpoints of tab:flowadapt.
REGIME_ALPHA_BETA = ((0.45, 0.55), (0.75, 0.75), (0.85, 0.45))


@dataclass(frozen=True)
class SmallWorldSpec:
    """How E_op is built.

    Args:
        alpha, beta: weights of the connection and isolation costs (default: free flow,
            ``regime_table[0]``).
        per_regime: take alpha, beta from each scene's ``regime`` by ``regime_table`` (put
            :class:`~swift_pyg.flow.FlowRegimeLabel` first) instead of ``alpha``, ``beta``.
        regime_table: (alpha, beta) of the free, synchronized and congested regimes.
        varphi: the connection-cost exponent.
        distance, scale: see :func:`~.distance.scene_distances` (``scale``: ``"median_nn"`` or metres).
        schedule: the annealing schedule (T0, eta, H, initial set), :class:`~.anneal.AnnealSchedule`.
        self_loops: add i -> i to E_op (the paper's ``e_ii = 1``).
    """

    alpha: float = REGIME_ALPHA_BETA[0][0]
    beta: float = REGIME_ALPHA_BETA[0][1]
    per_regime: bool = False
    regime_table: tuple = REGIME_ALPHA_BETA
    varphi: float = 3.0
    distance: str = "t0"
    scale: str | float = "median_nn"
    schedule: AnnealSchedule = field(default_factory=AnnealSchedule)
    self_loops: bool = True

    def __post_init__(self):
        if isinstance(self.schedule, dict):
            object.__setattr__(self, "schedule", AnnealSchedule(**self.schedule))
        object.__setattr__(self, "regime_table", tuple(tuple(float(v) for v in row) for row in self.regime_table))
        if len(self.regime_table) != 3 or any(len(row) != 2 for row in self.regime_table):
            raise ValueError(f"SmallWorldSpec.regime_table needs (alpha, beta) for 3 regimes, got {self.regime_table}")
        if self.distance not in DISTANCES:
            raise ValueError(f"SmallWorldSpec.distance must be one of {sorted(DISTANCES)}, got {self.distance!r}")
        if self.scale != "median_nn" and not (isinstance(self.scale, (int, float)) and self.scale > 0):
            raise ValueError(f"SmallWorldSpec.scale must be 'median_nn' or a positive length (m), got {self.scale!r}")
        if not self.varphi > 0:
            raise ValueError(f"SmallWorldSpec.varphi must be positive, got {self.varphi}")

    def replace(self, **changes) -> SmallWorldSpec:
        return dataclasses.replace(self, **changes)

    def to_dict(self) -> dict:
        """Plain values (lists, no tuples) for YAML configurations and checkpoints."""
        out = dataclasses.asdict(self)
        out["regime_table"] = [list(row) for row in self.regime_table]
        return out

    @classmethod
    def from_dict(cls, values: dict | None) -> SmallWorldSpec:
        values = dict(values or {})
        unknown = sorted(set(values) - {f.name for f in dataclasses.fields(cls)})
        if unknown:
            raise ValueError(f"SmallWorldSpec has no field(s) {unknown}")
        return cls(**values)

    def weights(self, data) -> dict:
        """``alpha``, ``beta`` for the scenes of ``data`` (per scene with ``per_regime``)."""
        if not self.per_regime:
            return {"alpha": self.alpha, "beta": self.beta}
        if "regime" not in data:
            raise ValueError("SmallWorldSpec(per_regime=True) needs data.regime: put FlowRegimeLabel before it")
        table = torch.tensor(self.regime_table, device=data.x.device)[data.regime.view(-1)]
        return {"alpha": table[:, 0], "beta": table[:, 1]}

    def distances(self, x: Tensor, x_mask: Tensor, batch: Tensor | None = None):
        """:func:`~.distance.scene_distances` with this spec's distance and scale: ``dist [B, N, N]``,
        ``valid [B, N]``, the length scale per scene ``[B]`` (m)."""
        return scene_distances(x, x_mask, batch, self.distance, self.scale)
