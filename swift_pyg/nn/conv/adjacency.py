r"""The three interaction adjacencies of the paper (Definitions of :math:`M_p`, :math:`M_i`, :math:`M_t`).

Edges follow ``docs/data_contract.md``: an edge ``j -> i`` (``edge_index[0] = j``, ``edge_index[1] = i``) with weight
:math:`e_{ij} \in [0, 1]` means agent i is influenced by agent j; :math:`A[i, j] = e_{ij}`.

* direct: :math:`M_p(i, j) = e_{ij} \lor e_{ji}`, for soft edges :math:`1 - (1 - e_{ij})(1 - e_{ji})`;
* co-influenced: :math:`M_i(i, j) = \sum_k e_{ik} e_{jk} / \sum_p e_{pk}` (i and j share an influencer k);
* co-influencing: :math:`M_t(i, j) = \sum_k e_{ki} e_{kj} / \sum_p e_{kp}` (i and j influence the same k).

All three are symmetric. The sparse builders return ``(index, weight)`` of the non-zero entries with
``index[0] = j`` (column, message source) and ``index[1] = i`` (row, receiver); the dense builders work on
``[B, N, N]`` padded adjacency. :func:`normalize` gives :math:`D^{-1/2} M D^{-1/2}`.
"""

from __future__ import annotations

import torch
from torch import Tensor
from torch_geometric.utils import coalesce, scatter


def _weights(edge_index: Tensor, edge_weight: Tensor | None, dtype=torch.float) -> Tensor:
    if edge_weight is None:
        return torch.ones(edge_index.size(1), dtype=dtype, device=edge_index.device)
    return edge_weight


def _pairs_by_group(group: Tensor, num_groups: int) -> tuple[Tensor, Tensor]:
    """All ordered pairs (a, b) of edges that share ``group`` (their source or their target)."""
    order = torch.argsort(group, stable=True)
    grouped = group[order]
    counts = torch.bincount(grouped, minlength=num_groups)
    start = torch.cumsum(counts, 0) - counts
    size = counts[grouped]
    left = torch.repeat_interleave(torch.arange(group.numel(), device=group.device), size)
    offset = torch.arange(left.numel(), device=group.device) - torch.repeat_interleave(
        torch.cumsum(size, 0) - size, size
    )
    right = start[grouped[left]] + offset
    return order[left], order[right]


def merge_duplicates(
    edge_index: Tensor, edge_weight: Tensor | None, num_nodes: int, merged: bool = False
) -> tuple[Tensor, Tensor]:
    """``(edge_index, weight)`` sorted, duplicate edges merged by their largest weight (1 without weights): the
    edges every adjacency builds on. ``merged``: they come from this function already (returned as given); the
    builders and the convolutions' plans take it too."""
    if merged:
        return edge_index, edge_weight
    return coalesce(edge_index, _weights(edge_index, edge_weight), num_nodes, reduce="max")


def direct_adjacency(edge_index: Tensor, edge_weight: Tensor | None, num_nodes: int, merged: bool = False):
    """:math:`M_p`: the edges in both directions, merged by a (soft) logical or."""
    edge_index, w = merge_duplicates(edge_index, edge_weight, num_nodes, merged)
    loop = edge_index[0] == edge_index[1]
    index = torch.cat((edge_index, edge_index[:, ~loop].flip(0)), 1)
    keep = torch.cat((1 - w, 1 - w[~loop]))
    index, keep = coalesce(index, keep, num_nodes, reduce="mul")
    return index, 1 - keep


def _second_order(
    edge_index: Tensor, edge_weight: Tensor | None, num_nodes: int, via_sources: bool, merged: bool = False
):
    """Pairs of edges that share an agent k (their source, or their target), weighted
    ``e e' / (sum of k's edge weights)``, summed per (i, j)."""
    edge_index, w = merge_duplicates(edge_index, edge_weight, num_nodes, merged)
    source, target = edge_index
    shared, other = (source, target) if via_sources else (target, source)
    fan = scatter(w, shared, 0, num_nodes, reduce="sum")
    a, b = _pairs_by_group(shared, num_nodes)
    value = w[a] * w[b] / fan[shared[a]]
    return coalesce(torch.stack((other[b], other[a])), value, num_nodes, reduce="sum")


def co_influenced_adjacency(edge_index: Tensor, edge_weight: Tensor | None, num_nodes: int, merged: bool = False):
    r""":math:`M_i(i, j) = \sum_k e_{ik} e_{jk} / \sum_p e_{pk}`: pairs of targets of each source k."""
    return _second_order(edge_index, edge_weight, num_nodes, via_sources=True, merged=merged)


def co_influencing_adjacency(edge_index: Tensor, edge_weight: Tensor | None, num_nodes: int, merged: bool = False):
    r""":math:`M_t(i, j) = \sum_k e_{ki} e_{kj} / \sum_p e_{kp}`: pairs of sources of each target k."""
    return _second_order(edge_index, edge_weight, num_nodes, via_sources=False, merged=merged)


def inverse_power(value: Tensor, exponent: float) -> Tensor:
    """``value ** exponent`` (a negative exponent) where ``value > 0``, else 0, with finite gradients everywhere: a
    node whose edges all weigh 0 (dropped candidates of the learned graph) gets no messages and no NaN."""
    positive = value > 0
    return torch.where(positive, value.masked_fill(~positive, 1.0).pow(exponent), torch.zeros_like(value))


def normalize(index: Tensor, weight: Tensor, num_nodes: int) -> Tensor:
    """Weights of :math:`D^{-1/2} M D^{-1/2}` with :math:`D = \\operatorname{diag}(\\sum_j M(i, j))`;
    isolated nodes (D = 0) get no messages."""
    degree = scatter(weight, index[1], 0, num_nodes, reduce="sum")
    inv_sqrt = inverse_power(degree, -0.5)
    return inv_sqrt[index[0]] * weight * inv_sqrt[index[1]]


def dense_adjacencies(adj: Tensor) -> dict[str, Tensor]:
    """The three matrices of ``[B, N, N]`` adjacency ``adj[b, i, j] = e_ij`` (padded scenes), densely."""
    col = adj.sum(-2, keepdim=True)  # sum_p e_pk, per column k
    row = adj.sum(-1, keepdim=True)  # sum_p e_kp, per row k
    inv_col, inv_row = inverse_power(col, -1.0), inverse_power(row, -1.0)
    direct = adj + adj.transpose(-1, -2) - adj * adj.transpose(-1, -2)
    eye = torch.eye(adj.size(-1), dtype=torch.bool, device=adj.device)
    direct = torch.where(eye, torch.diagonal(adj, dim1=-2, dim2=-1).unsqueeze(-1).expand_as(adj), direct)
    return {
        "direct": direct,
        "co_influenced": (adj * inv_col) @ adj.transpose(-1, -2),
        "co_influencing": adj.transpose(-1, -2) @ (adj * inv_row),
    }


def dense_normalize(m: Tensor) -> Tensor:
    """:math:`D^{-1/2} M D^{-1/2}` of ``[B, N, N]`` matrices."""
    inv_sqrt = inverse_power(m.sum(-1), -0.5)
    return inv_sqrt.unsqueeze(-1) * m * inv_sqrt.unsqueeze(-2)
