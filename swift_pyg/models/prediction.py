"""What every model of :mod:`swift_pyg.models` returns, read the same way by metrics, training and tools."""

from __future__ import annotations

from typing import NamedTuple

import torch
from torch import Tensor


class Prediction(NamedTuple):
    """What every model returns: K modes per agent, ``trajectory [N, K, T, 2]`` (scene frame), Laplace
    ``scale [N, K, T, 2]`` (None for models without one) and ``prob [N, K]``; then what SWIFT also outputs
    (None for the other models): the Flow Regime Encoder's ``regime_logits [B, 3]`` (None without it), the
    graph parameters ``params [B, 3]`` (alpha, beta, gamma), the interaction graph ``edge_index [2, E]`` (E_le or
    the radius graph), the learner's ``edge_prob [C]`` over its ``candidates [2, C]``. ``agents``: where a model
    decoded only some agents (its ``forward(..., agents=mask)``, as training decodes the scored ones), the boolean
    mask ``[N]`` of those, whose modes the first three fields then hold in their order; None: every agent's."""

    trajectory: Tensor
    scale: Tensor | None
    prob: Tensor
    regime_logits: Tensor | None = None
    params: Tensor | None = None
    edge_index: Tensor | None = None
    edge_prob: Tensor | None = None
    candidates: Tensor | None = None
    agents: Tensor | None = None

    def of(self, mask: Tensor) -> tuple[Tensor, Tensor | None, Tensor]:
        """``(trajectory, scale, prob)`` of the agents of ``mask`` (bool ``[N]``): every agent's indexed by it, or
        the decoded agents' as they are when they are those of ``mask``."""
        if self.agents is None:
            return self.trajectory[mask], None if self.scale is None else self.scale[mask], self.prob[mask]
        if self.agents is not mask and not torch.equal(self.agents, mask):
            raise ValueError("Prediction.of: the modes are of other agents than the mask asks for")
        return self.trajectory, self.scale, self.prob


def decoded(mask: Tensor | None) -> Tensor | slice:
    """The rows of the agents a model decodes: those of ``mask`` (bool ``[N]``), or every agent's (None)."""
    return slice(None) if mask is None else mask


#: Inputs are divided by this scale (metres, m/s) before the first layer, so that they are of order one.
FEATURE_SCALE = 10.0


def history_features(x: Tensor, x_mask: Tensor) -> Tensor:
    """The masked, scaled history features and the mask as one more feature: ``[N, H, F + 1]``."""
    observed = torch.where(x_mask.unsqueeze(-1), x, 0.0)  # not x * mask: an unobserved NaN would stay NaN
    return torch.cat((observed / FEATURE_SCALE, x_mask.unsqueeze(-1).to(x.dtype)), -1)


def extrapolate(position: Tensor, velocity: Tensor, dt, horizon: int, batch: Tensor | None = None) -> Tensor:
    """Constant-velocity positions at t0 + s dt, s = 1..T: ``[N, T, 2]`` from ``position, velocity [N, 2]``;
    ``dt`` a float or per scene ``[B]`` (``batch.dt``, indexed by ``batch``)."""
    dt = torch.as_tensor(dt, dtype=position.dtype, device=position.device)
    if dt.dim() and dt.numel() > 1:
        dt = dt[batch]
    dt = dt.reshape(-1, 1, 1) if dt.dim() else dt
    steps = torch.arange(1, horizon + 1, device=position.device, dtype=position.dtype).view(1, -1, 1)
    return position.unsqueeze(1) + steps * dt * velocity.unsqueeze(1)


def offsets_and_scales(out: Tensor, prior: Tensor) -> tuple[Tensor, Tensor]:
    """Positions and Laplace scales from a decoder's per-step output ``out [..., T, 4]`` (offsets, raw
    scales): ``prior`` (the constant-velocity positions, broadcast to ``[..., T, 2]``) plus the accumulated
    offsets, and ``softplus(raw) + 1e-3``."""
    # contiguous first: softplus over the strided slice is several times slower
    return prior + out[..., :2].cumsum(-2), torch.nn.functional.softplus(out[..., 2:].contiguous()) + 1e-3
