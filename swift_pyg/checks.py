"""Input checks shared by the parts that read scenes: a non-finite value is an error naming the field and where
it is, never a NaN prediction or loss."""

from __future__ import annotations

import torch
from torch import Tensor


def check_finite(name: str, value: Tensor) -> None:
    """``value`` holds only finite numbers; else a ``ValueError`` naming ``name`` and the first bad index."""
    if not torch.isfinite(value).all():
        bad = (~torch.isfinite(value)).nonzero()[0].tolist()
        raise ValueError(f"{name} holds non-finite values (first at index {bad})")


def check_scene_inputs(data) -> None:
    """A model's inputs: the observed history steps of ``data.x`` and the positions ``data.pos`` finite."""
    check_finite("x (observed steps)", data.x[data.x_mask])
    if "pos" in data:
        check_finite("pos", data.pos)
