"""E_op for PyG scenes: the annealer applied to ``Data`` / ``Batch`` objects, and the caching transform."""
from __future__ import annotations

import torch
from torch import Tensor
from torch_geometric.data import Batch, Data
from torch_geometric.transforms import BaseTransform

from .anneal import AnnealSchedule, anneal, split_edge_index, to_edge_index
from .distance import scene_distances

#: Default weights: the middle of the paper's optimal range for free flow (its Table "flowadapt"), the
#: regime of about 90 % of NGSIM scenes; per-regime values come from the flow regime encoder.
DEFAULT_ALPHA, DEFAULT_BETA = 0.45, 0.55
# (alpha, beta) per flow regime (free, synchronized, congested): the midpoints of the paper's table of
# optimal ranges (tab:flowadapt: free [0.4-0.5] / [0.5-0.6], synchronized [0.7-0.8] / [0.7-0.8],
# congested [0.8-0.9] / [0.4-0.5]).
REGIME_ALPHA_BETA = ((0.45, 0.55), (0.75, 0.75), (0.85, 0.45))


def small_world_edges(data, alpha=DEFAULT_ALPHA, beta=DEFAULT_BETA, varphi: float = 3.0, distance: str = "t0",
                      scale="median_nn", schedule: AnnealSchedule = AnnealSchedule(), self_loops: bool = True,
                      generator: torch.Generator | None = None) -> Tensor:
    """The optimized edge set E_op of every scene of a ``Data`` or ``Batch``, as ``edge_index``.

    ``alpha``/``beta`` are scalars or per scene ``[num_graphs]``. Edges follow DESIGN.md (row 0 = source j,
    row 1 = target i, for j in N*(i)); ``self_loops`` adds i -> i, the paper's ``e_ii = 1``.
    """
    batch = getattr(data, "batch", None)
    dist, valid, _ = scene_distances(data.x, data.x_mask, batch, distance, scale)
    connected, _ = anneal(dist, valid, alpha, beta, varphi, schedule, generator)
    return to_edge_index(connected, valid, self_loops)


class SmallWorldGraph(BaseTransform):
    r"""Add the small-world interaction edges E_op (Algorithm 1) to a scene as ``edge_index``.

    Use it as a ``pre_transform`` so that a PyG dataset computes E_op once and caches it. Called on one
    ``Data`` it anneals that scene with a generator seeded by ``seed``; :meth:`apply_batched` anneals many
    scenes at once (the datasets of :mod:`swift_pyg.data` use it for their ``pre_transform``), seeded once
    per chunk, so a dataset's edges are reproducible for a given order of scenes.

    Args:
        alpha, beta, varphi: the cost of :mod:`.cost` (defaults: free flow, :math:`\varphi = 3`).
        per_regime: take alpha, beta from the scene's ``regime`` (put
            :class:`~swift_pyg.flow.FlowRegimeLabel` before this transform) by :data:`REGIME_ALPHA_BETA`
            instead of ``alpha``, ``beta``.
        distance, scale: see :func:`~.distance.scene_distances`.
        schedule: :class:`~.anneal.AnnealSchedule`.
        self_loops: add i -> i (the paper's edge rule).
        seed: seed of the annealer's generator.
    """

    def __init__(self, alpha: float = DEFAULT_ALPHA, beta: float = DEFAULT_BETA, varphi: float = 3.0,
                 distance: str = "t0", scale="median_nn", schedule: AnnealSchedule = AnnealSchedule(),
                 self_loops: bool = True, seed: int = 0, per_regime: bool = False):
        self.alpha_beta = (alpha, beta)
        self.kwargs = dict(varphi=varphi, distance=distance, scale=scale, schedule=schedule, self_loops=self_loops)
        self.seed, self.per_regime = seed, per_regime

    def weights(self, data) -> dict:
        """``alpha``, ``beta`` for the scenes of ``data`` (per scene with ``per_regime``)."""
        if not self.per_regime:
            return dict(zip(("alpha", "beta"), self.alpha_beta, strict=True))
        if "regime" not in data:
            raise ValueError("SmallWorldGraph(per_regime=True) needs data.regime: put FlowRegimeLabel before it")
        table = torch.tensor(REGIME_ALPHA_BETA, device=data.x.device)[data.regime.view(-1)]
        return {"alpha": table[:, 0], "beta": table[:, 1]}

    def forward(self, data: Data) -> Data:
        generator = torch.Generator(device=data.x.device).manual_seed(self.seed)
        data.edge_index = small_world_edges(data, generator=generator, **self.weights(data), **self.kwargs)
        return data

    def apply_batched(self, data_list: list[Data], batch_size: int = 256) -> list[Data]:
        """Add E_op to every scene of ``data_list``, annealing ``batch_size`` scenes at a time."""
        generator = torch.Generator().manual_seed(self.seed)
        for start in range(0, len(data_list), batch_size):
            chunk = data_list[start:start + batch_size]
            batch = Batch.from_data_list(chunk)
            edges = small_world_edges(batch, generator=generator, **self.weights(batch), **self.kwargs)
            for data, own in zip(chunk, split_edge_index(edges, batch.batch, len(chunk)), strict=True):
                data.edge_index = own
        return data_list

    def __repr__(self) -> str:
        weights = "per_regime=True" if self.per_regime else "alpha={!r}, beta={!r}".format(*self.alpha_beta)
        args = ", ".join(f"{k}={v!r}" for k, v in self.kwargs.items() if k != "schedule")
        return f"{type(self).__name__}({weights}, {args}, seed={self.seed})"
