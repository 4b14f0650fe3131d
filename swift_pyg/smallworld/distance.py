"""Pairwise agent distances phi(i, j) of the scenes of a batch, dense and dimensionless.

Scenes are padded to ``[B, N]`` (``valid`` marks real agents). Distances are divided by a characteristic
length so that the information-acquisition cost is dimensionless (see :func:`characteristic_length`).
"""

from __future__ import annotations

import torch
from torch import Tensor

from ..checks import check_finite
from ..dense import scene_slots, to_dense
from ..edges import pairwise_distances

#: Lower bound (m) of the per-scene characteristic length (coincident agents would make it zero).
MIN_LENGTH = 1.0


def euclidean_t0(x: Tensor, x_mask: Tensor) -> Tensor:
    """Euclidean distance at t0 (the last history step) of ``[B, N, H, F]`` padded histories: ``[B, N, N]``."""
    pos = x[:, :, -1, :2]
    return pairwise_distances(pos)


def mean_history(x: Tensor, x_mask: Tensor) -> Tensor:
    """Mean Euclidean distance over the history steps where both agents are observed: ``[B, N, N]``.

    Every agent is observed at t0, so each pair shares at least that step.
    """
    pos = x[..., :2].transpose(1, 2)  # [B, H, N, 2]
    mask = x_mask.transpose(1, 2)
    both = (mask[..., :, None] & mask[..., None, :]).to(x.dtype)  # [B, H, N, N]
    dist = pairwise_distances(pos)
    return (dist * both).sum(1) / both.sum(1).clamp(min=1)


DISTANCES = {"t0": euclidean_t0, "history": mean_history}


def characteristic_length(dist: Tensor, valid: Tensor, min_length: float = MIN_LENGTH) -> Tensor:
    """Per scene: the median over agents of the distance to the nearest other agent, at least
    ``min_length`` metres (also for single-agent scenes): ``[B]``."""
    n = dist.size(-1)
    eye = torch.eye(n, dtype=torch.bool, device=dist.device)
    pair = valid[:, :, None] & valid[:, None, :] & ~eye
    nearest = dist.masked_fill(~pair, float("inf")).amin(-1)  # [B, N]
    nearest = nearest.masked_fill(~valid | torch.isinf(nearest), float("nan"))
    length = nearest.nanmedian(-1).values
    return torch.nan_to_num(length, nan=min_length).clamp(min=min_length)


def scene_distances(
    x: Tensor, x_mask: Tensor, batch: Tensor | None = None, distance: str = "t0", scale: str | float = "median_nn"
) -> tuple[Tensor, Tensor, Tensor]:
    """Dimensionless pairwise distances of the scenes of a PyG batch.

    Args:
        x, x_mask: node-level histories ``[N_total, H, F]`` and masks ``[N_total, H]``.
        batch: scene of each node (``None``: one scene).
        distance: ``"t0"`` (Euclidean at t0), ``"history"`` (mean over the jointly observed history), or a
            callable ``(x [B, N, H, F], x_mask [B, N, H]) -> [B, N, N]`` of padded scenes (masked steps are 0).
        scale: ``"median_nn"`` (per scene, :func:`characteristic_length`) or a fixed length in metres.

    Returns:
        ``dist [B, N, N]`` (0 on padding), ``valid [B, N]``, and the length used per scene ``[B]`` (m).
    """
    check_finite("x", x[x_mask])
    if not callable(distance) and distance not in DISTANCES:
        raise ValueError(f"distance must be one of {sorted(DISTANCES)} or a callable, got {distance!r}")
    distance_fn = distance if callable(distance) else DISTANCES[distance]
    slots = scene_slots(torch.zeros(x.size(0), dtype=torch.long, device=x.device) if batch is None else batch)
    dense_x, dense_mask, valid = to_dense(x, slots), to_dense(x_mask, slots), slots.mask
    dist = distance_fn(dense_x.masked_fill(~dense_mask[..., None], 0.0), dense_mask)
    pair = valid[:, :, None] & valid[:, None, :]
    dist = dist.masked_fill(~pair, 0.0)
    if scale == "median_nn":
        length = characteristic_length(dist, valid)
    elif isinstance(scale, (int, float)) and scale > 0:
        length = torch.full((dist.size(0),), float(scale), dtype=dist.dtype, device=dist.device)
    else:
        raise ValueError(f"scale must be 'median_nn' or a positive length in metres, got {scale!r}")
    return dist / length[:, None, None], valid, length
