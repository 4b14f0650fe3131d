"""PyG transforms on scene graphs."""

from __future__ import annotations

import zlib

import torch
from torch_geometric.data import Data
from torch_geometric.transforms import BaseTransform, Compose

from .frame import compose_frame, heading_at_t0, move_to_frame
from .windows import history_velocities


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

    def __repr__(self) -> str:  # every setting: a repr keys a dataset cache
        return f"{type(self).__name__}(agent={self.agent!r}, default_heading={self.default_heading})"


#: Metres per unit of :class:`NoisyHistory`'s noise level rho (the paper leaves the unit open).
NOISE_UNIT_M = 0.1


class NoisyHistory(BaseTransform):
    r"""A noisy sensor's view of a scene: Gaussian noise on every observed history position, the velocities and
    the scene frame derived again from the corrupted positions, the future left clean (the paper's
    ``tab:robustness``, where models trained on clean data are evaluated on noisy observations).

    .. math::
        \tilde{\mathbf{p}}_i^t = \mathbf{p}_i^t + \boldsymbol{\epsilon}_i^t, \qquad
        \boldsymbol{\epsilon}_i^t \sim \mathcal{N}\big(\mathbf{0}, (\rho\, u)^2 \mathbf{I}_2\big),
        \qquad t \le t_0,

    with :math:`\rho` the paper's noise level, whose unit the paper leaves open: here it counts units of ``unit``
    metres (default :data:`NOISE_UNIT_M`, 0.1 m, so :math:`\rho = 3` and :math:`6` are 0.3 m and 0.6 m of
    standard deviation per coordinate). The velocities become backward differences of the corrupted positions
    within the history (as the loaders derive them where a source gives none), and the scene moves into the
    frame of its centre agent (the one at the origin at t0) from that agent's corrupted position and heading
    (:class:`AgentFrame`); the future moves with it but is not corrupted, so the errors are those against the
    clean future. The noise of a scene is drawn from ``seed`` and its ``scene_id``: every model sees the same
    corruption, in any order. Use it as a ``transform`` of an evaluation set, not as a ``pre_transform``.

    Args:
        rho: noise level :math:`\rho` (0: the scene unchanged).
        unit: metres per unit of ``rho``.
        seed: seed of the noise.
    """

    def __init__(self, rho: float, unit: float = NOISE_UNIT_M, seed: int = 0):
        if rho < 0 or unit <= 0:
            raise ValueError(f"NoisyHistory: rho must be >= 0 and unit > 0, got rho={rho}, unit={unit}")
        self.rho, self.unit, self.seed = rho, unit, seed

    @property
    def sigma(self) -> float:
        """The standard deviation of the noise per coordinate (m)."""
        return self.rho * self.unit

    def forward(self, data: Data) -> Data:
        if self.rho == 0:
            return data
        generator = torch.Generator().manual_seed(zlib.crc32(f"{self.seed}/{data.scene_id}".encode()))
        mask = data.x_mask
        noise = torch.randn(data.x[..., :2].shape, generator=generator, dtype=data.x.dtype) * self.sigma
        positions = torch.where(mask.unsqueeze(-1), data.x[..., :2] + noise, data.x[..., :2])
        velocities, _ = history_velocities(positions.numpy(), mask.numpy(), float(torch.as_tensor(data.dt).view(-1)[0]))
        centre = int(data.x[:, -1, :2].norm(dim=-1).masked_fill(~mask[:, -1], float("inf")).argmin())
        data.x = torch.cat((positions, torch.from_numpy(velocities).to(data.x.dtype), data.x[..., 4:]), -1)
        data.pos = positions[:, -1].clone()
        return AgentFrame(centre)(data)

    def __repr__(self) -> str:
        return f"{type(self).__name__}(rho={self.rho}, unit={self.unit}, seed={self.seed})"


def with_noisy_history(dataset, rho: float, unit: float = NOISE_UNIT_M, seed: int = 0):
    """``dataset`` seen through :class:`NoisyHistory` ``(rho, unit, seed)`` after its own transform (unchanged for
    ``rho = 0``); returns it."""
    if rho:
        noise = NoisyHistory(rho, unit, seed)
        dataset.transform = noise if dataset.transform is None else Compose([dataset.transform, noise])
    return dataset
