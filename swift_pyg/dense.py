"""Dense ``[B, M, ...]`` layouts of the scenes of a PyG batch (``M``: agents of the largest scene).

:func:`dense_batch` returns what ``torch_geometric.utils.to_dense_batch`` returns with zero fill; it builds
the layout in less than half the operations (which counts in single-scene inference), and :func:`scene_slots`
lets several tensors of the same batch share one layout.
"""

from __future__ import annotations

from typing import NamedTuple

import torch
from torch import Tensor


class SceneSlots(NamedTuple):
    """Where each node of a sorted ``batch`` sits in the dense layout: ``index [N]`` = scene * M + position in
    its scene, ``mask [B, M]`` (True: a node)."""

    index: Tensor
    mask: Tensor


def scene_slots(batch: Tensor, batch_size: int | None = None) -> SceneSlots:
    """The layout of ``batch`` (sorted, as PyG batches are) over ``batch_size`` scenes (default: the last
    scene in ``batch`` + 1)."""
    counts = torch.bincount(batch, minlength=1 if batch_size is None else batch_size)
    size, largest = counts.numel(), int(counts.max()) if batch.numel() else 0
    position = torch.arange(batch.numel(), device=batch.device) - (torch.cumsum(counts, 0) - counts)[batch]
    index = batch * largest + position
    mask = torch.zeros(size * largest, dtype=torch.bool, device=batch.device).index_fill_(0, index, True)
    return SceneSlots(index, mask.view(size, largest))


def to_dense(x: Tensor, slots: SceneSlots) -> Tensor:
    """``x [N, ...]`` as ``[B, M, ...]``, zeros at padding (differentiable in ``x``)."""
    size, largest = slots.mask.shape
    out = x.new_zeros((size * largest, *x.shape[1:])).index_copy(0, slots.index, x)
    return out.view(size, largest, *x.shape[1:])


def dense_batch(x: Tensor, batch: Tensor | None = None, batch_size: int | None = None) -> tuple[Tensor, Tensor]:
    """``to_dense_batch(x, batch, batch_size=batch_size)``: ``[B, M, ...]`` (zero fill) and the mask ``[B, M]``
    (``batch`` None: one scene)."""
    batch = x.new_zeros(x.size(0), dtype=torch.long) if batch is None else batch
    slots = scene_slots(batch, batch_size)
    return to_dense(x, slots), slots.mask
