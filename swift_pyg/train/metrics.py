"""Trajectory metrics as ``torchmetrics.Metric`` subclasses over :mod:`swift_pyg.metrics`.

Each keeps sums and counts (``dist_reduce_fx="sum"``), so the value reduced over batches and ranks equals
the value over all agents at once. ``update`` takes the scored agents only: ``pred [N, K, T, 2]``,
``prob [N, K]``, ``y [N, T, 2]``, ``y_mask [N, T]``.
"""

from __future__ import annotations

import torch
from torch import Tensor
from torchmetrics import Metric

from ..metrics import ade_fde_sums, horizon_indices, most_probable, squared_error_sums
from ..protocol import Protocol, metric_name


class HorizonRMSE(Metric):
    """RMSE of the most probable mode at each horizon (s): a tensor ``[len(horizons)]`` in metres."""

    full_state_update = False

    def __init__(self, steps: int, horizons, hz: float, **kwargs):
        super().__init__(**kwargs)
        self.index = horizon_indices(horizons, hz)
        if max(self.index) >= steps:
            raise ValueError(
                f"HorizonRMSE: horizon {max(horizons)} s needs {max(self.index) + 1} future steps "
                f"at {hz} Hz, the model predicts {steps}"
            )
        self.add_state("squared", torch.zeros(steps, dtype=torch.float64), dist_reduce_fx="sum")
        self.add_state("count", torch.zeros(steps, dtype=torch.float64), dist_reduce_fx="sum")

    def update(self, pred: Tensor, prob: Tensor, y: Tensor, y_mask: Tensor) -> None:
        total, count = squared_error_sums(most_probable(pred, prob), y, y_mask)
        self.squared += total.double()
        self.count += count.double()

    def compute(self) -> Tensor:
        return (self.squared / self.count).sqrt()[self.index]


class _Displacement(Metric):
    full_state_update = False

    def __init__(self, k: int | None = None, **kwargs):
        super().__init__(**kwargs)
        self.k = k
        self.add_state("total", torch.zeros((), dtype=torch.float64), dist_reduce_fx="sum")
        self.add_state("agents", torch.zeros((), dtype=torch.float64), dist_reduce_fx="sum")

    def update(self, pred: Tensor, prob: Tensor, y: Tensor, y_mask: Tensor) -> None:
        ade, fde, agents = ade_fde_sums(pred, y, y_mask, prob, self.k)
        self.total += (fde if self.final else ade).double()
        self.agents += agents

    def compute(self) -> Tensor:
        return self.total / self.agents


class MinADE(_Displacement):
    """minADE_k (m) over the ``k`` most probable modes (all when None)."""

    final = False


class MinFDE(_Displacement):
    """minFDE_k (m) over the ``k`` most probable modes (all when None)."""

    final = True


def trajectory_metrics(protocol: Protocol) -> dict:
    """The metrics the protocol reports: ``rmse`` (at its horizons, if any), ``min_ade[_k]`` and ``min_fde[_k]``
    for each of its k (:func:`swift_pyg.protocol.metric_name`)."""
    metrics = (
        {"rmse": HorizonRMSE(protocol.fut_steps, protocol.rmse_horizons, protocol.hz)} if protocol.rmse_horizons else {}
    )
    metrics.update({metric_name("min_ade", k): MinADE(k) for k in protocol.ade_k})
    metrics.update({metric_name("min_fde", k): MinFDE(k) for k in protocol.fde_k})
    return metrics
