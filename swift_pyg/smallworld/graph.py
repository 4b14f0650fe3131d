"""E_op for PyG scenes: the annealer applied to ``Data`` / ``Batch`` objects, and the caching transform."""

from __future__ import annotations

import torch
from torch import Tensor
from torch_geometric.data import Data
from torch_geometric.transforms import BaseTransform

from ..batching import batch_of
from ..edges import split_edge_index, to_edge_index
from .anneal import anneal
from .spec import SmallWorldSpec

#: The fields of a scene that :func:`small_world_edges` reads (``regime`` for a per-regime spec).
E_OP_FIELDS = ("x", "x_mask", "regime")


def _spec(spec: SmallWorldSpec | None, fields: dict) -> SmallWorldSpec:
    spec = SmallWorldSpec() if spec is None else spec
    return spec.replace(**fields) if fields else spec


def small_world_edges(
    data, spec: SmallWorldSpec | None = None, generator: torch.Generator | None = None, alpha=None, beta=None, **fields
) -> Tensor:
    """The optimized edge set E_op of every scene of a ``Data`` or ``Batch``, as ``edge_index``.

    Args:
        data: scenes with ``x``, ``x_mask`` (and ``regime`` for a per-regime spec).
        spec: :class:`~.spec.SmallWorldSpec` (default: its defaults); ``**fields`` replace some of its fields.
        generator: the annealer's random numbers.
        alpha, beta: scalars or per scene ``[num_graphs]``, in place of the spec's weights (e.g. the Flow
            Regime Encoder's).

    Edges follow ``docs/data_contract.md`` (row 0 = source j, row 1 = target i, for j in N*(i)); the spec's
    ``self_loops`` adds i -> i, the paper's ``e_ii = 1``.
    """
    spec = _spec(spec, fields)
    weights = spec.weights(data) if alpha is None or beta is None else {"alpha": alpha, "beta": beta}
    dist, valid, _ = spec.distances(data.x, data.x_mask, getattr(data, "batch", None))
    connected, _ = anneal(dist, valid, weights["alpha"], weights["beta"], spec.varphi, spec.schedule, generator)
    return to_edge_index(connected, valid, spec.self_loops)


class SmallWorldGraph(BaseTransform):
    r"""Add the small-world interaction edges E_op (Algorithm 1) to a scene as ``edge_index``.

    Use it as a ``pre_transform`` so that a PyG dataset computes E_op once and caches it (its ``repr``,
    part of the datasets' cache key, holds every field of the spec). Called on one ``Data`` it anneals that
    scene with a generator seeded by ``seed``; :meth:`apply_batched` anneals many scenes at once (the
    datasets of :mod:`swift_pyg.data` use it for their ``pre_transform``), seeded once per chunk, so a
    dataset's edges are reproducible for a given order of scenes.

    Args:
        spec: :class:`~.spec.SmallWorldSpec`; ``**fields`` replace some of its fields
            (``SmallWorldGraph(per_regime=True)``).
        seed: seed of the annealer's generator.
    """

    def __init__(self, spec: SmallWorldSpec | None = None, seed: int = 0, **fields):
        self.spec, self.seed = _spec(spec, fields), seed

    def forward(self, data: Data) -> Data:
        generator = torch.Generator(device=data.x.device).manual_seed(self.seed)
        data.edge_index = small_world_edges(data, self.spec, generator)
        return data

    def apply_batched(self, data_list: list[Data], batch_size: int = 256) -> list[Data]:
        """Add E_op to every scene of ``data_list``, annealing ``batch_size`` scenes at a time."""
        generator = torch.Generator().manual_seed(self.seed)
        for start in range(0, len(data_list), batch_size):
            chunk = data_list[start : start + batch_size]
            batch = batch_of(chunk, E_OP_FIELDS)
            edges = small_world_edges(batch, self.spec, generator)
            for data, own in zip(chunk, split_edge_index(edges, batch.batch, len(chunk)), strict=True):
                data.edge_index = own
        return data_list

    def __repr__(self) -> str:
        return f"{type(self).__name__}({self.spec!r}, seed={self.seed})"
