r"""The small-world graph settings: one frozen :class:`SmallWorldSpec` that everything building E_op reads.

The dataset pre-transform (:class:`~.graph.SmallWorldGraph`), SWIFT's online E_op and the length scale of its
learned graph, the graph report, the configurations' ``graph:`` section and the command line all take their
values from here, and a checkpoint carries the spec it was trained with.

Defaults: neutral weights, alpha = beta = 0.5 in every regime (:data:`NEUTRAL_REGIME_TABLE`). The paper's
table of optimal ranges per regime (tab:flowadapt) is an output of its grid search on its data, not an input:
the per-regime table comes from a file the package's own grid search writes (:func:`write_regime_table`,
``SmallWorldSpec(regime_table="table.json")``); the paper's midpoints are kept as
:data:`PAPER_REGIME_TABLE` for comparison (``swift-pyg experiment flowadapt`` compares the three; the README gives
its result). :math:`\varphi = 3` as in the paper; distances at t0 divided by each scene's median nearest-neighbour
distance (see :mod:`.distance`).
"""

from __future__ import annotations

import dataclasses
import json
from dataclasses import dataclass, field
from pathlib import Path

import torch
from torch import Tensor

from ..flow.statistics import REGIMES
from .anneal import AnnealSchedule
from .distance import DISTANCES, scene_distances

#: (alpha, beta) per flow regime (free, synchronized, congested): the default, neutral in every regime.
NEUTRAL_REGIME_TABLE = ((0.5, 0.5), (0.5, 0.5), (0.5, 0.5))
#: The midpoints of the paper's published optimal ranges (tab:flowadapt: free [0.4-0.5] / [0.5-0.6],
#: synchronized [0.7-0.8] / [0.7-0.8], congested [0.8-0.9] / [0.4-0.5]), for comparison only.
PAPER_REGIME_TABLE = ((0.45, 0.55), (0.75, 0.75), (0.85, 0.45))
#: The tables ``SmallWorldSpec(regime_table=NAME)`` takes by name (e.g. ``graph.regime_table=paper``).
NAMED_REGIME_TABLES = {"neutral": NEUTRAL_REGIME_TABLE, "paper": PAPER_REGIME_TABLE}


def write_regime_table(path: str | Path, table, source: str) -> Path:
    """Write a per-regime (alpha, beta) table as JSON (``regime_table``, ``regimes``, ``source``: how it was
    obtained), the file ``SmallWorldSpec(regime_table=path)`` reads."""
    path = Path(path)
    rows = [[float(a), float(b)] for a, b in table]
    path.write_text(json.dumps({"regime_table": rows, "regimes": list(REGIMES), "source": source}, indent=2))
    return path


def read_regime_table(path: str | Path) -> tuple:
    """The table of a file of :func:`write_regime_table`; errors name the file."""
    try:
        values = json.loads(Path(path).read_text())["regime_table"]
    except (OSError, ValueError, KeyError, TypeError) as error:
        raise ValueError(f"{path}: not a regime table file ({type(error).__name__}: {error})") from error
    return tuple(tuple(row) for row in values)


@dataclass(frozen=True)
class SmallWorldSpec:
    """How E_op is built.

    Args:
        alpha, beta: weights of the connection and isolation costs.
        per_regime: take alpha, beta from each scene's ``regime`` by ``regime_table`` (put
            :class:`~swift_pyg.flow.FlowRegimeLabel` first) instead of ``alpha``, ``beta``.
        regime_table: (alpha, beta) of the free, synchronized and congested regimes, a name of
            :data:`NAMED_REGIME_TABLES` (``paper``: :data:`PAPER_REGIME_TABLE`) or the path of a file of
            :func:`write_regime_table` (its values, not the name or path, then make the spec and its cache key).
        varphi: the connection-cost exponent.
        distance, scale: see :func:`~.distance.scene_distances` (``scale``: ``"median_nn"`` or metres).
        schedule: the annealing schedule (T0, eta, H, initial set), :class:`~.anneal.AnnealSchedule`.
        self_loops: add i -> i to E_op (the paper's ``e_ii = 1``).
    """

    alpha: float = 0.5
    beta: float = 0.5
    per_regime: bool = False
    regime_table: tuple | str = NEUTRAL_REGIME_TABLE
    varphi: float = 3.0
    distance: str = "t0"
    scale: str | float = "median_nn"
    schedule: AnnealSchedule = field(default_factory=AnnealSchedule)
    self_loops: bool = True

    def __post_init__(self):
        if isinstance(self.schedule, dict):
            object.__setattr__(self, "schedule", AnnealSchedule(**self.schedule))
        table = self.regime_table
        if isinstance(table, str) and table in NAMED_REGIME_TABLES:
            table = NAMED_REGIME_TABLES[table]
        elif isinstance(table, (str, Path)):
            table = read_regime_table(table)
        object.__setattr__(self, "regime_table", tuple(tuple(float(v) for v in row) for row in table))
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
