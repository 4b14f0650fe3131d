"""Rigid 2-D frame changes shared by scenes (numpy) and PyG ``Data`` (torch).

A scene frame is given by ``origin`` and ``theta``: ``world = R(theta) @ local + origin``. Moving into an
agent's frame at t0 translates by its position and rotates by minus its heading, so models see
translation- and rotation-invariant inputs; :func:`to_world` maps predictions back.
"""

from __future__ import annotations

import numpy as np
import torch


def _lib(value):
    return torch if isinstance(value, torch.Tensor) else np


def rotate(points, cos, sin):
    """Rotate ``[..., 2]`` points by the angle whose cosine and sine are given (broadcastable)."""
    lib = _lib(points)
    px, py = points[..., 0], points[..., 1]
    return lib.stack((cos * px - sin * py, sin * px + cos * py), -1)


def to_world(points, origin, theta):
    """Map ``[..., 2]`` points from a scene frame to the world frame: ``R(theta) @ p + origin``.

    ``origin`` ``[..., 2]`` and ``theta`` ``[...]`` broadcast against the leading dimensions of ``points``
    (for node-level predictions of a PyG batch, index them with ``data.batch`` first).
    """
    lib = _lib(points)
    theta = torch.as_tensor(theta, dtype=points.dtype) if lib is torch else np.asarray(theta)
    while theta.ndim < points.ndim - 1:
        theta = theta[..., None]
    origin = torch.as_tensor(origin, dtype=points.dtype) if lib is torch else np.asarray(origin)
    while origin.ndim < points.ndim:
        origin = origin[..., None, :]
    return rotate(points, lib.cos(theta), lib.sin(theta)) + origin


def heading_at_t0(positions, mask, default: float = 0.0, min_displacement: float = 1.0):
    """Heading (rad) at t0 of one agent from its observed ``[H, 2]`` history, or of many at once
    (``positions [..., H, 2]``, ``mask [..., H]``: an array of headings ``[...]``).

    The direction from the earliest observed position to the one at t0 (the last step); this is robust to
    the position noise of real trajectories. Where the agent moved less than ``min_displacement`` metres
    (standing still, or only observed at t0) the heading is ``default`` (e.g. the road direction).
    """
    if _lib(positions) is torch:
        positions, mask = positions.detach().cpu().numpy(), mask.detach().cpu().numpy()
    first = np.take_along_axis(positions, mask.argmax(-1)[..., None, None], -2)[..., 0, :]
    dx, dy = np.moveaxis((positions[..., -1, :] - first).astype(np.float64), -1, 0)
    heading = np.where(np.sqrt(dx * dx + dy * dy) < min_displacement, default, np.arctan2(dy, dx))
    return float(heading) if heading.ndim == 0 else heading


def move_to_frame(fields: dict, masks: dict, centre, heading) -> dict:
    """Express position fields in the frame centred at ``centre`` with ``heading`` along +x.

    ``fields`` maps a name to ``(array, kind)`` with kind ``"point"`` (translated and rotated) or
    ``"vector"`` (rotated only), each ``[..., 2]``; ``masks`` maps the same names to the validity mask
    of the leading dimensions, whose masked entries are set to zero. Returns the moved arrays by name.
    One frame (``centre [2]``, a float ``heading``) or one per row (numpy arrays ``centre [..., 2]`` and
    ``heading [...]`` broadcast against the fields' leading dimensions).
    """
    cos, sin = np.cos(-heading), np.sin(-heading)
    if np.ndim(heading) == 0:
        cos, sin = float(cos), float(sin)
    moved = {}
    for name, (value, kind) in fields.items():
        out = rotate(value - centre if kind == "point" else value, cos, sin)
        mask = masks[name][..., None]
        moved[name] = out * mask if _lib(out) is torch else np.where(mask, out, 0.0)
    return moved


def move_scene_arrays(x, x_mask, centre, heading, y=None, y_mask=None, lanes=None, lane_mask=None) -> dict:
    """A scene's arrays in the frame at ``centre`` / ``heading`` (one, or one per row, as :func:`move_to_frame`):
    the histories ``x [..., H, F]`` (positions translated and rotated, velocities rotated, the other features
    kept) and, where given, the future ``y`` and the ``lanes`` (points); masked entries zero. Returns ``{"x": ...,
    "y": ..., "lane_pos": ...}`` for those given."""
    fields = {"pos": (x[..., 0:2], "point"), "vel": (x[..., 2:4], "vector")}
    masks = {"pos": x_mask, "vel": x_mask}
    if y is not None:
        fields["y"], masks["y"] = (y, "point"), y_mask
    if lanes is not None:
        fields["lane_pos"], masks["lane_pos"] = (lanes, "point"), lane_mask
    moved = move_to_frame(fields, masks, centre, heading)
    x = x.copy()
    x[..., 0:2], x[..., 2:4] = moved.pop("pos"), moved.pop("vel")
    return {"x": x, **moved}


def compose_frame(origin, theta: float, centre, heading: float):
    """The (origin, theta) of a frame at ``centre``/``heading`` given in a frame (origin, theta)."""
    return to_world(centre, origin, theta), theta + heading
