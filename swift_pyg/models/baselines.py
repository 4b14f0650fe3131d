"""Baselines that need no training."""

from __future__ import annotations

import torch
from torch import Tensor, nn
from torch_geometric.utils import scatter

from ..losses import trajectory_loss
from .prediction import Prediction, extrapolate, history_features, offsets_and_scales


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
        traj = extrapolate(x[:, -1, :2], self.velocity(x, data.x_mask), self.dt, self.horizon)
        return traj.unsqueeze(1), x.new_ones(x.size(0), 1)

    def extra_repr(self) -> str:
        return f"horizon={self.horizon}, dt={self.dt}, velocity_steps={self.velocity_steps}"


class LSTMBaseline(nn.Module):
    r"""LSTM encoder-decoder with neighbour pooling, in the spirit of CS-LSTM (Deo & Trivedi, 2018).

    Every agent's masked history is encoded by an LSTM; each agent's code is concatenated with the
    max-pool of the codes of its scene (the neighbourhood pooling) and decoded by an LSTM into T steps of
    offsets and Laplace scales, accumulated on the constant-velocity extrapolation from t0 (as SWIFT's). One
    mode (``K = 1``), with the output of :class:`~swift_pyg.models.SWIFT` so that the same losses, metrics
    and evaluation apply.

    Args:
        features: history features per step; horizon: T; hidden: LSTM width.

    Shapes:
        - input: a ``Data``/``Batch`` with ``x [N, H, F]``, ``x_mask [N, H]``, ``pos [N, 2]``, ``batch``
        - output: :class:`Prediction` ``(trajectory [N, 1, T, 2], scale [N, 1, T, 2], prob [N, 1])``
    """

    def __init__(self, features: int = 4, horizon: int = 25, hidden: int = 64):
        super().__init__()
        self.horizon = horizon
        self.embed = nn.Linear(features + 1, hidden)
        self.encoder = nn.LSTM(hidden, hidden, batch_first=True)
        self.decoder = nn.LSTM(2 * hidden, hidden, batch_first=True)
        self.out = nn.Linear(hidden, 4)

    def forward(self, data):
        x, mask = data.x, data.x_mask
        batch = (
            data.batch
            if getattr(data, "batch", None) is not None
            else torch.zeros(x.size(0), dtype=torch.long, device=x.device)
        )
        steps = torch.relu(self.embed(history_features(x, mask)))
        _, (h, _) = self.encoder(steps)
        code = h[-1]  # [N, hidden]
        pooled = scatter(code, batch, 0, reduce="max")[batch]  # the scene's neighbourhood
        context = torch.cat((code, pooled), -1).unsqueeze(1).expand(-1, self.horizon, -1)
        decoded, _ = self.decoder(context)
        out = self.out(decoded)  # [N, T, 4]
        trajectory, scale = offsets_and_scales(out, extrapolate(data.pos, x[:, -1, 2:4], data.dt, self.horizon, batch))
        return Prediction(trajectory.unsqueeze(1), scale.unsqueeze(1), x.new_ones(x.size(0), 1))

    def loss(self, data, out: Prediction) -> dict[str, Tensor]:
        """L_a of the highway protocol (L_MSE + L_NLL) over ``data.target_mask``, as ``trajectory`` and
        ``total`` (the form of :meth:`SWIFT.loss`)."""
        t = data.target_mask
        loss = trajectory_loss(out.trajectory[t], out.scale[t], out.prob[t], data.y[t], data.y_mask[t], "highway")
        return {"trajectory": loss, "total": loss}
