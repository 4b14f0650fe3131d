"""Baseline interaction graphs on the same scenes, batched in torch (PyG's radius / knn need pyg-lib).

All follow DESIGN.md's convention (edge j -> i: agent i is influenced by agent j) and contain no
self-loops; scenes are given by the PyG ``batch`` vector.
"""
from __future__ import annotations

import torch
from torch import Tensor

from ..dense import dense_batch
from .anneal import to_edge_index


def _dense_distances(pos: Tensor, batch: Tensor | None):
    dense, valid = dense_batch(pos, batch)
    dist = torch.cdist(dense, dense, compute_mode="donot_use_mm_for_euclid_dist")
    n = dist.size(-1)
    pair = valid[:, :, None] & valid[:, None, :] & ~torch.eye(n, dtype=torch.bool, device=pos.device)
    return dist.masked_fill(~pair, float("inf")), valid, pair


def radius_edges(pos: Tensor, batch: Tensor | None = None, r: float = 15.0) -> Tensor:
    """Every pair of agents of a scene closer than ``r`` metres, both directions."""
    dist, valid, _ = _dense_distances(pos, batch)
    return to_edge_index(dist <= r, valid)


def knn_edges(pos: Tensor, batch: Tensor | None = None, k: int = 3) -> Tensor:
    """Each agent i is influenced by its ``k`` nearest agents (fewer in scenes of at most k agents)."""
    dist, valid, pair = _dense_distances(pos, batch)
    k = min(k, dist.size(-1) - 1)
    if k <= 0:
        return torch.zeros(2, 0, dtype=torch.long, device=pos.device)
    index = dist.topk(k, dim=-1, largest=False).indices
    links = torch.zeros_like(pair).scatter_(2, index, True) & pair
    return to_edge_index(links, valid)


def complete_edges(pos: Tensor, batch: Tensor | None = None) -> Tensor:
    """Every ordered pair of distinct agents of a scene."""
    _, valid, pair = _dense_distances(pos, batch)
    return to_edge_index(pair, valid)
