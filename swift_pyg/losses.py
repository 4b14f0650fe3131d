r"""Training losses of SWIFT (paper, Training Details), all masked over future steps and agents.

Predictions are ``pred [N, K, T, 2]`` (K modes), Laplace scales ``scale [N, K, T, 2]`` (> 0), mode
probabilities ``prob [N, K]``; ground truth ``y [N, T, 2]`` with ``y_mask [N, T]``. Pass the scored agents
only (e.g. ``[data.target_mask]``); agents without any valid future step are left out.
"""

from __future__ import annotations

import torch
import torch.nn.functional as F
from torch import Tensor

from .metrics import displacement, edges_in, most_probable, top_k, valid_agents
from .protocol import Protocol, get_protocol


def _mode_ade(pred: Tensor, y: Tensor, y_mask: Tensor) -> Tensor:
    """Average displacement of every mode over each agent's valid steps: ``[N, K]``."""
    mask = y_mask.unsqueeze(1).to(pred.dtype)
    return (displacement(pred, y) * mask).sum(-1) / mask.sum(-1).clamp(min=1)


def laplace_nll(pred: Tensor, scale: Tensor, prob: Tensor, y: Tensor, y_mask: Tensor) -> Tensor:
    r""":math:`L_\mathrm{NLL}`: Laplace negative log-likelihood of the best mode
    :math:`k^\star = \arg\min_k \sum_t \|\hat y_k^t - y^t\|` (mean over valid steps of
    :math:`\log(2\mu) + |y - \hat y| / \mu`, summed over x and y), plus the mode classification term
    :math:`-\frac12 \sum_k \tilde p_k \log p_k` with soft targets
    :math:`\tilde p_k \propto \exp(-\mathrm{ADE}_k)` (no gradient through the targets)."""
    valid = valid_agents(y_mask)
    pred, scale, prob, y, y_mask = pred[valid], scale[valid], prob[valid], y[valid], y_mask[valid]
    ade = _mode_ade(pred, y, y_mask)
    best = ade.argmin(-1)
    rows = torch.arange(pred.size(0), device=pred.device)
    mu, y_hat = scale[rows, best], pred[rows, best]  # [N, T, 2]
    nll = (torch.log(2 * mu) + (y - y_hat).abs() / mu).sum(-1)  # [N, T]
    mask = y_mask.to(pred.dtype)
    regression = (nll * mask).sum(-1) / mask.sum(-1)
    soft_target = torch.softmax(-ade.detach(), -1)
    classification = -0.5 * (soft_target * torch.log(prob.clamp(min=1e-9))).sum(-1)
    return (regression + classification).mean()


def ade_loss(pred: Tensor, prob: Tensor, y: Tensor, y_mask: Tensor, k: int | None = None) -> Tensor:
    r""":math:`L_\mathrm{ADE} = \min_{k \in \mathcal{K}} \frac1T \sum_t \|\hat y_k^t - y^t\|` over the ``k`` most
    probable modes (nuScenes setting)."""
    valid = valid_agents(y_mask)
    return _mode_ade(top_k(pred[valid], prob[valid], k), y[valid], y_mask[valid]).amin(-1).mean()


def mse_loss(pred: Tensor, prob: Tensor, y: Tensor, y_mask: Tensor) -> Tensor:
    r""":math:`L_\mathrm{MSE} = \frac1T \sum_t \|\hat y_{k^\dagger}^t - y^t\|^2` of the most probable mode
    :math:`k^\dagger = \arg\max_k p_k` (highway setting)."""
    valid = valid_agents(y_mask)
    pred, prob, y, y_mask = pred[valid], prob[valid], y[valid], y_mask[valid]
    best = most_probable(pred, prob)
    mask = y_mask.to(pred.dtype)
    return (((best - y) ** 2).sum(-1) * mask).sum(-1).div(mask.sum(-1)).mean()


def trajectory_loss(
    pred: Tensor, scale: Tensor, prob: Tensor, y: Tensor, y_mask: Tensor, protocol: str | Protocol, k: int | None = None
) -> Tensor:
    """:math:`L_a` of the protocol (:mod:`swift_pyg.protocol`): ``L_ADE + L_NLL`` for nuScenes, ``L_MSE + L_NLL``
    for the highway datasets."""
    nll = laplace_nll(pred, scale, prob, y, y_mask)
    if get_protocol(protocol).loss == "ade":
        return nll + ade_loss(pred, prob, y, y_mask, k)
    return nll + mse_loss(pred, prob, y, y_mask)


def regime_loss(logits: Tensor, regime: Tensor, ignore_index: int = -1) -> Tensor:
    """L_b: cross-entropy between the Flow Regime Encoder's logits ``[B, 3]`` and the regime labels
    ``[B]`` (0 free, 1 synchronized, 2 congested); scenes labelled ``ignore_index`` are left out."""
    return F.cross_entropy(logits, regime, ignore_index=ignore_index)


def total_loss(trajectory: Tensor, regime: Tensor, interaction: Tensor, weights) -> Tensor:
    r"""The paper's :math:`L = \lambda_a L_a + \lambda_b L_b + \lambda_c L_c` (``weights`` = the lambdas, per
    protocol :attr:`swift_pyg.protocol.Protocol.loss_weights`)."""
    la, lb, lc = weights
    return la * trajectory + lb * regime + lc * interaction


def interaction_loss(prob: Tensor, candidates: Tensor, target: Tensor, num_nodes: int) -> Tensor:
    """L_c: binary cross-entropy of the learned graph's candidate probabilities against the optimized edges
    E_op (``target`` edge_index; self-loops there are ignored, candidates never include them). Zero (with a
    gradient path) when there is no candidate, e.g. a batch of single-agent scenes."""
    if prob.numel() == 0:
        return prob.sum()
    label = edges_in(candidates, target, num_nodes).to(prob.dtype)
    return F.binary_cross_entropy(prob.clamp(1e-6, 1 - 1e-6), label)
