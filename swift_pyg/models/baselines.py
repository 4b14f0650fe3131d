"""Baselines that need no training."""
from __future__ import annotations

import torch
from torch import Tensor, nn


class ConstantVelocity(nn.Module):
    r"""Constant-velocity prediction of every agent from its state at t0.

    .. math::
        \hat{\mathbf{p}}_i^{t_0 + s\,\Delta t} = \mathbf{p}_i^{t_0} + s\,\Delta t\,\mathbf{v}_i,
        \qquad s = 1, \dots, T,

    with :math:`\mathbf{v}_i` the velocity features (``x[:, -1, 2:4]``) at t0, or, with
    ``velocity_steps = m > 0``, the mean velocity over the last ``m`` history steps
    :math:`(\mathbf{p}^{t_0} - \mathbf{p}^{t_0 - m\Delta t}) / (m \Delta t)` where both are observed
    (it falls back to the features at t0 otherwise), which is less sensitive to position noise.

    Args:
        horizon: number of future steps T.
        dt: step length (s).
        velocity_steps: see above; 0 uses the velocity features at t0.

    Shapes:
        - input: a ``Data``/``Batch`` with ``x`` ``[N, H, F]`` (x, y, vx, vy, ...) and ``x_mask`` ``[N, H]``
        - output: ``(trajectories [N, 1, T, 2], probabilities [N, 1])``
    """

    def __init__(self, horizon: int = 25, dt: float = 0.2, velocity_steps: int = 0):
        super().__init__()
        self.horizon, self.dt, self.velocity_steps = horizon, dt, velocity_steps

    def velocity(self, x: Tensor, x_mask: Tensor) -> Tensor:
        vel = x[:, -1, 2:4]
        m = self.velocity_steps
        if m > 0 and m < x.size(1):
            mean = (x[:, -1, :2] - x[:, -1 - m, :2]) / (m * self.dt)
            vel = torch.where(x_mask[:, -1 - m, None], mean, vel)
        return vel

    def forward(self, data) -> tuple[Tensor, Tensor]:
        x = data.x
        steps = torch.arange(1, self.horizon + 1, device=x.device, dtype=x.dtype) * self.dt
        traj = x[:, -1, None, :2] + steps[:, None] * self.velocity(x, data.x_mask)[:, None]
        return traj.unsqueeze(1), x.new_ones(x.size(0), 1)

    def extra_repr(self) -> str:
        return f"horizon={self.horizon}, dt={self.dt}, velocity_steps={self.velocity_steps}"
