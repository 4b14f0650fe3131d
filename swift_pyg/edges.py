"""Graph utilities for the scenes of a PyG batch: one pairwise distance, radius / k-NN / complete edges, and
the conversions between dense ``[B, N, N]`` link masks and ``edge_index``.

Batched in torch (PyG's ``radius_graph`` / ``knn_graph`` need pyg-lib). Every edge set follows the convention of
``docs/data_contract.md``: ``e_ij = 1`` (agent i is influenced by agent j) is the edge j -> i, ``edge_index[0] = j``
(source), ``edge_index[1] = i`` (target). The baseline graphs contain no self-loops.
"""

from __future__ import annotations

import torch
from torch import Tensor

from .dense import dense_batch


def pairwise_distances(a: Tensor, b: Tensor | None = None) -> Tensor:
    """Euclidean distances ``[..., N, M]`` between the points ``a [..., N, D]`` and ``b [..., M, D]``
    (default ``a``), computed exactly (``cdist`` without the matrix-product shortcut, whose rounding leaves
    about 1e-3 on the diagonal)."""
    return torch.cdist(a, a if b is None else b, compute_mode="donot_use_mm_for_euclid_dist")


def dense_distances(pos: Tensor, batch: Tensor | None = None) -> tuple[Tensor, Tensor, Tensor, Tensor]:
    """The scenes' positions ``[B, M, 2]``, their distances ``[B, M, M]``, ``valid [B, M]`` and ``pair
    [B, M, M]`` (two distinct real agents of a scene)."""
    dense, valid = dense_batch(pos, batch)
    dist = pairwise_distances(dense)
    eye = torch.eye(dist.size(-1), dtype=torch.bool, device=pos.device)
    return dense, dist, valid, valid[:, :, None] & valid[:, None, :] & ~eye


def edges_of(adjacency, edge_weight: Tensor | None = None) -> tuple[Tensor, Tensor | None]:
    """``(edge_index, edge_weight)`` of an adjacency in any form PyG's layers take (``Adj``): an ``edge_index``
    ``[2, E]`` with optional weights as it is, or a sparse *transposed* adjacency ``adj_t`` (``torch.sparse`` COO
    or CSR, or torch_sparse's ``SparseTensor``), whose entry ``[i, j]`` is the weight of the edge ``j -> i``, as
    ``GCNConv`` reads it; its values are the edge weights."""
    from torch_geometric.utils import is_sparse, to_edge_index

    if not is_sparse(adjacency):
        return adjacency, edge_weight
    if edge_weight is not None:
        raise ValueError("edge_weight goes with an edge_index; a sparse adjacency carries its weights as its values")
    index, weight = to_edge_index(adjacency)
    return index.flip(0), weight


#: Default radius (m) of the radius graph: the baseline of the graph report and of SWIFT without SWIN.
RADIUS_M = 15.0


def radius_edges(pos: Tensor, batch: Tensor | None = None, r: float = RADIUS_M) -> Tensor:
    """Every pair of agents of a scene closer than ``r`` metres, both directions."""
    _, dist, valid, pair = dense_distances(pos, batch)
    return to_edge_index(pair & (dist <= r), valid)


def knn_edges(pos: Tensor, batch: Tensor | None = None, k: int = 3) -> Tensor:
    """Each agent i is influenced by its ``k`` nearest agents (fewer in scenes of at most k agents)."""
    _, dist, valid, pair = dense_distances(pos, batch)
    k = min(k, dist.size(-1) - 1)
    if k <= 0:
        return torch.zeros(2, 0, dtype=torch.long, device=pos.device)
    index = dist.masked_fill(~pair, float("inf")).topk(k, dim=-1, largest=False).indices
    return to_edge_index(torch.zeros_like(pair).scatter_(2, index, True) & pair, valid)


def complete_edges(pos: Tensor, batch: Tensor | None = None) -> Tensor:
    """Every ordered pair of distinct agents of a scene."""
    _, _, valid, pair = dense_distances(pos, batch)
    return to_edge_index(pair, valid)


def to_edge_index(connected: Tensor, valid: Tensor, self_loops: bool = False) -> Tensor:
    """Edges of ``connected [B, N, N]`` (``connected[b, i, j]``: i is influenced by j) in a PyG batch's node
    numbering (scenes in order, padding skipped), as ``edge_index`` (j -> i); ``self_loops`` adds i -> i
    (the paper's edge rule ``e_ii = 1``)."""
    return edge_slots(connected, valid, self_loops)[0]


def edge_slots(connected: Tensor, valid: Tensor, self_loops: bool = False) -> tuple[Tensor, Tensor]:
    """:func:`to_edge_index` and, for each edge, where it sits in the dense layout: ``[3, E]`` rows scene b,
    target slot i and source slot j (``connected[b, i, j]``); ``connected`` may broadcast to ``[B, N, N]``."""
    n = connected.size(-1)
    offset = torch.cumsum(valid.sum(-1), 0) - valid.sum(-1)
    node = offset[:, None] + valid.long().cumsum(-1) - 1  # global index of each valid slot
    links = connected & valid[:, :, None] & valid[:, None, :]
    if self_loops:
        links = links | (torch.eye(n, dtype=torch.bool, device=connected.device) & valid[:, :, None])
    bs, i, j = links.nonzero(as_tuple=True)
    return torch.stack((node[bs, j], node[bs, i])), torch.stack((bs, i, j))


def split_edge_index(edge_index: Tensor, batch: Tensor, num_graphs: int) -> list[Tensor]:
    """The edges of each graph of a batch, renumbered from 0 within their graph (``batch`` assigns nodes
    to graphs; an edge belongs to its target's graph)."""
    counts = torch.bincount(batch, minlength=num_graphs)
    starts = (torch.cumsum(counts, 0) - counts).tolist()
    graph = batch[edge_index[1]]
    order = torch.argsort(graph, stable=True)
    edge_index, graph = edge_index[:, order], graph[order]
    bounds = torch.searchsorted(graph, torch.arange(num_graphs + 1, device=graph.device)).tolist()
    return [edge_index[:, bounds[g] : bounds[g + 1]] - starts[g] for g in range(num_graphs)]
