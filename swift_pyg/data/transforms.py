"""PyG transforms on scene graphs."""

from __future__ import annotations

import torch
from torch_geometric.data import Data
from torch_geometric.transforms import BaseTransform

from .frame import compose_frame, heading_at_t0, move_to_frame


class AgentFrame(BaseTransform):
    r"""Move a scene's ``Data`` into the frame of one of its agents at t0.

    Translates by the agent's position and rotates by minus its heading (from its observed history; a
    standing agent keeps ``default_heading`` relative to the current frame), moving ``x`` (positions and
    velocities), ``pos``, ``y`` and ``lane_pos``; ``origin``/``theta`` are updated so that
    :func:`swift_pyg.data.to_world` maps predictions in the new frame to the world frame.

    Args:
        agent: node index, or ``"target"`` for the first agent of ``target_mask``.
        default_heading: heading used where the agent moved less than 1 m over its history (rad).
    """

    def __init__(self, agent: int | str = "target", default_heading: float = 0.0):
        self.agent, self.default_heading = agent, default_heading

    def forward(self, data: Data) -> Data:
        data = data.clone()
        agent = int(data.target_mask.nonzero()[0, 0]) if self.agent == "target" else int(self.agent)
        heading = heading_at_t0(data.x[agent, :, :2], data.x_mask[agent], self.default_heading)
        centre = data.x[agent, -1, :2].clone()
        fields = {
            "pos_hist": (data.x[..., 0:2], "point"),
            "vel": (data.x[..., 2:4], "vector"),
            "pos": (data.pos, "point"),
        }
        masks = {"pos_hist": data.x_mask, "vel": data.x_mask, "pos": torch.ones_like(data.pos[:, 0], dtype=torch.bool)}
        for name, mask in (("y", "y_mask"), ("lane_pos", "lane_mask")):
            if name in data:
                fields[name], masks[name] = (data[name], "point"), data[mask]
        moved = move_to_frame(fields, masks, centre, heading)
        data.x = torch.cat((moved.pop("pos_hist"), moved.pop("vel"), data.x[..., 4:]), -1)
        for name, value in moved.items():
            data[name] = value
        origin, theta = compose_frame(data.origin[0], float(data.theta[0]), centre, heading)
        data.origin, data.theta = origin.view(1, 2), torch.tensor([theta], dtype=data.theta.dtype)
        return data

    def __repr__(self) -> str:
        return f"{type(self).__name__}(agent={self.agent!r})"
