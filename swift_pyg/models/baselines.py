"""Baselines: constant velocity (no parameters), an LSTM encoder-decoder and MLPs on the history and the
nearest neighbours, all with SWIFT's output so that the same losses, metrics and evaluation apply."""

from __future__ import annotations

import torch
from torch import Tensor, nn
from torch_geometric.utils import scatter

from ..checks import check_scene_inputs
from ..dense import dense_batch
from ..edges import dense_distances
from ..losses import trajectory_loss
from .prediction import FEATURE_SCALE, Prediction, decoded, extrapolate, history_features, offsets_and_scales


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

    def forward(self, data, agents: Tensor | None = None) -> Prediction:
        """Every agent's prediction, or with ``agents`` (bool ``[N]``) those agents' (:class:`Prediction`)."""
        check_scene_inputs(data)
        rows = decoded(agents)
        x = data.x[rows]
        traj = extrapolate(x[:, -1, :2], self.velocity(x, data.x_mask[rows]), self.dt, self.horizon)
        return Prediction(traj.unsqueeze(1), None, x.new_ones(x.size(0), 1), agents=agents)

    def extra_repr(self) -> str:
        return f"horizon={self.horizon}, dt={self.dt}, velocity_steps={self.velocity_steps}"


def single_mode_loss(data, out: Prediction) -> dict[str, Tensor]:
    """L_a of the highway protocol (L_MSE + L_NLL) over ``data.target_mask``, as ``trajectory`` and ``total``
    (the form of :meth:`SWIFT.loss`): the loss of the one-mode baselines."""
    t = data.target_mask
    loss = trajectory_loss(*out.of(t), data.y[t], data.y_mask[t], "highway")
    return {"trajectory": loss, "total": loss}


def _batch_of(data) -> Tensor:
    batch = getattr(data, "batch", None)
    return batch if batch is not None else torch.zeros(data.x.size(0), dtype=torch.long, device=data.x.device)


def nearest_states(state: Tensor, batch: Tensor, k: int) -> Tensor:
    """For each agent, its ``k`` nearest agents of the scene by position at t0: their states ``state [N, 4]``
    (x, y, vx, vy) relative to its own and a presence flag, ``[N, k, 5]`` (zeros where the scene has fewer)."""
    dense, valid = dense_batch(state, batch)  # [B, M, 4]
    _, dist, _, pair = dense_distances(state[:, :2], batch)
    n = min(k, dist.size(-1))
    near = dist.masked_fill(~pair, float("inf")).topk(n, dim=-1, largest=False)  # [B, M, n]
    found = near.values.isfinite()
    scene = torch.arange(dense.size(0), device=state.device).view(-1, 1, 1)
    relative = (dense[scene, near.indices] - dense.unsqueeze(2)) * found.unsqueeze(-1)
    features = torch.cat((relative, found.unsqueeze(-1).to(state.dtype)), -1)[valid]  # [N, n, 5]
    return nn.functional.pad(features, (0, 0, 0, k - n))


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

    def forward(self, data, agents: Tensor | None = None) -> Prediction:
        """Every agent's prediction, or with ``agents`` (bool ``[N]``) those agents' (every agent is encoded for
        the pooling either way)."""
        check_scene_inputs(data)
        x, mask, batch = data.x, data.x_mask, _batch_of(data)
        steps = torch.relu(self.embed(history_features(x, mask)))
        _, (h, _) = self.encoder(steps)
        code = h[-1]  # [N, hidden]
        pooled = scatter(code, batch, 0, reduce="max")[batch]  # the scene's neighbourhood
        rows = decoded(agents)
        context = torch.cat((code[rows], pooled[rows]), -1).unsqueeze(1).expand(-1, self.horizon, -1)
        out = self.out(self.decoder(context)[0])  # [n, T, 4]
        prior = extrapolate(data.pos[rows], x[rows, -1, 2:4], data.dt, self.horizon, batch[rows])
        trajectory, scale = offsets_and_scales(out, prior)
        return Prediction(trajectory.unsqueeze(1), scale.unsqueeze(1), out.new_ones(out.size(0), 1), agents=agents)

    loss = staticmethod(single_mode_loss)


class MLPBaseline(nn.Module):
    r"""A multi-layer perceptron on each agent's own history and, with ``neighbours = k > 0``, the states of its
    k nearest agents at t0: how much the history alone, and the nearest neighbours added to it, can predict.

    .. math::
        \hat{\mathbf{p}}_i^{t_0 + s\,\Delta t} = \mathbf{p}_i^{t_0} + s\,\Delta t\,\mathbf{v}_i +
        \sum_{u \le s} \mathrm{MLP}\big(\mathbf{h}_i \,\Vert\, \mathbf{n}_{i,1} \,\Vert \dots \Vert\,
        \mathbf{n}_{i,k}\big)_u,

    with :math:`\mathbf{h}_i` the agent's masked history (positions relative to its own at t0, velocities,
    the observation mask) and :math:`\mathbf{n}_{i,j} = (\mathbf{x}_j - \mathbf{x}_i, 1)` the state at t0
    of its j-th nearest agent relative to its own (zeros where the scene has fewer). Every agent of a scene is
    predicted in one pass, with Laplace scales and one mode (``K = 1``), and trained with the highway loss.

    Args:
        features: history features per step (x, y, vx, vy, ...); history: history steps H (t0 included);
        horizon: T; neighbours: k (0: the history alone); hidden: width of the two hidden layers.

    Shapes:
        - input: a ``Data``/``Batch`` with ``x [N, H, F]``, ``x_mask [N, H]``, ``pos [N, 2]``, ``batch``
        - output: :class:`Prediction` ``(trajectory [N, 1, T, 2], scale [N, 1, T, 2], prob [N, 1])``
    """

    def __init__(self, features: int = 4, history: int = 16, horizon: int = 25, neighbours: int = 0,
                 hidden: int = 256):  # fmt: skip
        super().__init__()
        self.history, self.horizon, self.neighbours = history, horizon, neighbours
        inputs = history * (features + 1) + 5 * neighbours
        self.net = nn.Sequential(
            nn.Linear(inputs, hidden), nn.GELU(), nn.Linear(hidden, hidden), nn.GELU(), nn.Linear(hidden, 4 * horizon)
        )
        self.reset_parameters()

    def reset_parameters(self):
        for layer in self.net:
            if isinstance(layer, nn.Linear):
                layer.reset_parameters()

    def forward(self, data, agents: Tensor | None = None) -> Prediction:
        """Every agent's prediction, or with ``agents`` (bool ``[N]``) those agents'."""
        check_scene_inputs(data)
        x, mask, batch = data.x, data.x_mask, _batch_of(data)
        if x.size(1) != self.history:
            raise ValueError(f"MLPBaseline(history={self.history}) got scenes of {x.size(1)} history steps")
        own = x.clone()
        own[..., :2] = x[..., :2] - x[:, -1:, :2]  # positions relative to the agent's own at t0
        inputs = [history_features(own, mask).flatten(1)]
        if self.neighbours:
            inputs.append(nearest_states(x[:, -1, :4], batch, self.neighbours).flatten(1) / FEATURE_SCALE)
        rows = decoded(agents)
        out = self.net(torch.cat(inputs, -1)[rows]).view(-1, self.horizon, 4)
        prior = extrapolate(data.pos[rows], x[rows, -1, 2:4], data.dt, self.horizon, batch[rows])
        trajectory, scale = offsets_and_scales(out, prior)
        return Prediction(trajectory.unsqueeze(1), scale.unsqueeze(1), out.new_ones(out.size(0), 1), agents=agents)

    loss = staticmethod(single_mode_loss)

    def extra_repr(self) -> str:
        return f"history={self.history}, horizon={self.horizon}, neighbours={self.neighbours}"
