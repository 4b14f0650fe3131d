"""Functional trajectory metrics, all masked. Predictions are ``[N, K, T, 2]`` (K modes) or ``[N, T, 2]``.

Every function takes the agents to score already selected (e.g. ``pred[data.target_mask]``). The
``*_sums`` forms return sums and counts so that callers (and torchmetrics wrappers) can reduce over
batches and ranks exactly before dividing.
"""

from __future__ import annotations

import torch
from torch import Tensor


def displacement(pred: Tensor, y: Tensor) -> Tensor:
    """Euclidean error per mode and step: ``[N, K, T, 2]`` vs ``[N, T, 2]`` -> ``[N, K, T]``."""
    return torch.linalg.vector_norm(pred - y.unsqueeze(1), dim=-1)


def most_probable(pred: Tensor, prob: Tensor) -> Tensor:
    """The most probable mode of each agent: ``[N, K, T, 2]``, ``[N, K]`` -> ``[N, T, 2]``."""
    return pred[torch.arange(pred.size(0), device=pred.device), prob.argmax(-1)]


def top_k(pred: Tensor, prob: Tensor | None, k: int | None) -> Tensor:
    """The ``k`` most probable modes (all modes when ``k`` is None or ``prob`` is None)."""
    if k is None or prob is None or k >= pred.size(1):
        return pred
    index = prob.topk(k, dim=-1).indices
    return pred.gather(1, index[:, :, None, None].expand(-1, -1, *pred.shape[2:]))


def squared_error_sums(pred: Tensor, y: Tensor, y_mask: Tensor) -> tuple[Tensor, Tensor]:
    """Per-step sum of squared displacement over valid agents, and their count: ``[T]``, ``[T]``."""
    sq = ((pred - y) ** 2).sum(-1) * y_mask
    return sq.sum(0), y_mask.sum(0)


def rmse_per_step(pred: Tensor, y: Tensor, y_mask: Tensor) -> Tensor:
    """RMSE at every future step of single-mode predictions ``[N, T, 2]``; NaN where no agent is valid."""
    total, count = squared_error_sums(pred, y, y_mask)
    return (total / count).sqrt()


def departure_sums(pred: Tensor, reference: Tensor, y: Tensor, y_mask: Tensor, step: int, axis: int = 0) -> Tensor:
    r"""Sums for how a prediction departs from a reference one (constant velocity, say) against how the real
    future does, at future ``step`` along ``axis`` (0: the scene's heading), over the agents valid there.

    With :math:`a = \hat{y} - r` and :math:`b = y - r` per agent (single-mode ``[N, T, 2]`` each), returns
    ``[n, sum a, sum b, sum a^2, sum b^2, sum ab]``, which add over batches; :func:`departure_result` divides.
    """
    valid = y_mask[:, step]
    a = (pred[valid, step, axis] - reference[valid, step, axis]).double()
    b = (y[valid, step, axis] - reference[valid, step, axis]).double()
    return torch.stack([valid.sum().double(), a.sum(), b.sum(), (a * a).sum(), (b * b).sum(), (a * b).sum()])


def departure_result(sums: Tensor) -> dict:
    """The predicted and the real departure's standard deviation and their correlation, from
    :func:`departure_sums` (correlation NaN where either does not vary)."""
    n, sa, sb, saa, sbb, sab = sums.tolist()
    var_a, var_b, cov = saa / n - (sa / n) ** 2, sbb / n - (sb / n) ** 2, sab / n - sa * sb / n**2
    return {
        "predicted_std": max(var_a, 0.0) ** 0.5,
        "real_std": max(var_b, 0.0) ** 0.5,
        "correlation": cov / (var_a * var_b) ** 0.5 if var_a > 0 and var_b > 0 else float("nan"),
    }


def horizon_indices(seconds, hz: float) -> list[int]:
    """Future-step indices of the given horizons (s): the step at t0 + s is index ``s * hz - 1``."""
    return [int(round(s * hz)) - 1 for s in seconds]


def valid_agents(y_mask: Tensor) -> Tensor:
    """Agents with at least one valid future step: ``[N]`` bool."""
    return y_mask.any(-1)


def ade_fde_sums(
    pred: Tensor, y: Tensor, y_mask: Tensor, prob: Tensor | None = None, k: int | None = None
) -> tuple[Tensor, Tensor, Tensor]:
    """Sums of minADE_k and minFDE_k over agents with a valid future, and their count.

    ADE averages over each agent's valid steps; FDE is taken at its last valid step. The minimum is over
    the ``k`` most probable modes of ``pred`` ``[N, K, T, 2]``.
    """
    valid = valid_agents(y_mask)
    pred, y, y_mask = top_k(pred, prob, k)[valid], y[valid], y_mask[valid]
    err = displacement(pred, y)
    mask = y_mask.unsqueeze(1)
    ade = (err * mask).sum(-1) / mask.sum(-1)
    steps = torch.arange(y_mask.size(-1), device=y_mask.device)
    last = torch.where(y_mask, steps, -1).amax(-1)
    fde = err[torch.arange(err.size(0), device=err.device), :, last]
    return ade.amin(-1).sum(), fde.amin(-1).sum(), valid.sum()


def min_ade(pred: Tensor, y: Tensor, y_mask: Tensor, prob: Tensor | None = None, k: int | None = None) -> Tensor:
    """Mean minimum average displacement error over the ``k`` most probable modes."""
    ade, _, count = ade_fde_sums(pred, y, y_mask, prob, k)
    return ade / count


def min_fde(pred: Tensor, y: Tensor, y_mask: Tensor, prob: Tensor | None = None, k: int | None = None) -> Tensor:
    """Mean minimum final displacement error (at each agent's last valid step)."""
    _, fde, count = ade_fde_sums(pred, y, y_mask, prob, k)
    return fde / count


def edges_in(edges: Tensor, other: Tensor, num_nodes: int) -> Tensor:
    """``[E]`` mask of the edges of ``edges`` (``edge_index [2, E]``) that ``other`` also holds."""
    return torch.isin(edges[0] * num_nodes + edges[1], other[0] * num_nodes + other[1])


def edge_f1(predicted: Tensor, target: Tensor, num_nodes: int) -> float:
    """F1 score of a predicted edge set against a target edge set (``edge_index``; self-loops ignored)."""
    pred = predicted[:, predicted[0] != predicted[1]]
    true = target[:, target[0] != target[1]]
    hits = edges_in(pred, true, num_nodes).sum().item()
    if hits == 0:
        return 0.0
    precision, recall = hits / pred.size(1), hits / true.size(1)
    return 2 * precision * recall / (precision + recall)
