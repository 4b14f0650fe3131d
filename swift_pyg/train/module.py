"""The LightningModule around any model of :mod:`swift_pyg.models`."""

from __future__ import annotations

import math

import lightning as L
import torch
from torch import Tensor

from ..checkpoint import stamp
from ..models.registry import build_model
from ..protocol import resolve_protocol
from ..smallworld import SmallWorldSpec
from .metrics import trajectory_metrics

#: Learning-rate schedules of ``optim.schedule`` (see :class:`TrajectoryModule`).
SCHEDULES = ("cosine", "plateau")


class WarmupPlateau:
    """Learning-rate factor of the ``plateau`` schedule: linear warm-up over ``warm`` steps, then halved each
    time the validation loss has not improved for ``patience`` validations, down to ``floor``. A callable
    object, so ``LambdaLR`` keeps its state in the checkpoint (resumed runs continue it)."""

    def __init__(self, warm: int, patience: int = 2, factor: float = 0.5, floor: float = 0.01):
        self.warm, self.patience, self.factor, self.floor = warm, patience, factor, floor
        self.scale, self.best, self.bad = 1.0, math.inf, 0

    def __call__(self, step: int) -> float:
        return min(1.0, (step + 1) / self.warm) * self.scale

    def observe(self, loss: float) -> None:
        if loss < self.best:
            self.best, self.bad = loss, 0
            return
        self.bad += 1
        if self.bad >= self.patience:
            self.scale, self.bad = max(self.floor, self.scale * self.factor), 0


class TrajectoryModule(L.LightningModule):
    """Trains and evaluates ``model`` (a name of :data:`~swift_pyg.models.registry.MODEL_ARGUMENTS`).

    The loss is the model's own (``model.loss(batch, out)["total"]``, for SWIFT the paper's
    lambda_a L_a + lambda_b L_b + lambda_c L_c); AdamW, learning rate warmed up linearly over ``warmup``
    of the steps, then (``schedule="cosine"``) cosine decay to 1 % at ``max_epochs``, or (``"plateau"``, for
    runs stopped early or by a wall-clock cap, where the end is not known) halved whenever the validation loss
    has not improved for two epochs (:class:`WarmupPlateau`; warm-up over ``warmup`` of the first epoch).
    Validation and test report ``loss`` and the protocol's metrics (RMSE at its horizons, minADE_k /
    minFDE_k), reduced over ranks by :mod:`.metrics`.
    Every argument is saved in the checkpoint's hyper-parameters (stamped by :func:`swift_pyg.checkpoint.stamp`),
    so :func:`swift_pyg.checkpoint.load_model` rebuilds the model without this class's trainer; ``run_config`` (the
    whole run configuration, unused here) travels with it, so tools know the dataset a checkpoint was
    trained on.

    Args:
        model, model_config: a name of :data:`~swift_pyg.models.registry.MODEL_ARGUMENTS` and its arguments.
        protocol: a protocol name or mapping (:func:`swift_pyg.protocol.resolve_protocol`).
        graph: the :class:`~swift_pyg.smallworld.SmallWorldSpec` fields of E_op (SWIFT), as a dict.
        lr, weight_decay, warmup, schedule: the optimizer and its schedule (one of :data:`SCHEDULES`).
    """

    def __init__(
        self,
        model: str = "swift",
        model_config: dict | None = None,
        protocol: str | dict = "highway",
        graph: dict | None = None,
        lr: float = 1e-3,
        weight_decay: float = 1e-2,
        warmup: float = 0.1,
        run_config: dict | None = None,
        schedule: str = "cosine",
    ):
        super().__init__()
        if schedule not in SCHEDULES:
            raise ValueError(f"optim.schedule must be one of {SCHEDULES}, got {schedule!r}")
        self.save_hyperparameters()
        self.protocol = resolve_protocol(protocol)
        self.model = build_model(model, model_config or {}, self.protocol, SmallWorldSpec.from_dict(graph))
        self.metrics = torch.nn.ModuleDict(
            {split: torch.nn.ModuleDict(trajectory_metrics(self.protocol)) for split in ("val", "test")}
        )

    def on_save_checkpoint(self, checkpoint: dict) -> None:
        stamp(checkpoint)

    def forward(self, batch):
        return self.model(batch)

    def _losses(self, batch, stage: str) -> tuple[dict[str, Tensor], object]:
        out = self.model(batch, agents=batch.target_mask)  # only the scored agents are decoded
        losses = self.model.loss(batch, out)
        self.log_dict(
            {f"{stage}_{name}" if name != "total" else f"{stage}_loss": value for name, value in losses.items()},
            batch_size=batch.num_graphs,
            sync_dist=stage != "train",
            prog_bar=stage == "train",
            on_step=stage == "train",
            on_epoch=True,
        )
        return losses, out

    def training_step(self, batch, batch_idx):
        return self._losses(batch, "train")[0]["total"]

    def _evaluation_step(self, batch, split: str):
        _, out = self._losses(batch, split)
        t = batch.target_mask
        trajectory, _, prob = out.of(t)
        for metric in self.metrics[split].values():
            metric.update(trajectory, prob, batch.y[t], batch.y_mask[t])

    def validation_step(self, batch, batch_idx):
        self._evaluation_step(batch, "val")

    def test_step(self, batch, batch_idx):
        self._evaluation_step(batch, "test")

    def _log_metrics(self, split: str):
        metrics = self.metrics[split]
        values = {f"{split}_{name}": metric.compute() for name, metric in metrics.items() if name != "rmse"}
        if "rmse" in metrics:
            rmse = metrics["rmse"].compute()
            values.update({f"{split}_rmse_{h:g}s": rmse[i] for i, h in enumerate(self.protocol.rmse_horizons)})
        self.log_dict({k: v.float() for k, v in values.items()})
        for metric in metrics.values():
            metric.reset()

    def on_validation_epoch_end(self):
        self._log_metrics("val")

    def on_validation_end(self):
        fitting = self.trainer.state.fn == "fit" and not self.trainer.sanity_checking
        schedule = self.lr_schedulers() if fitting and self.hparams.schedule == "plateau" else None
        if schedule is not None and "val_loss" in self.trainer.callback_metrics:
            schedule.lr_lambdas[0].observe(float(self.trainer.callback_metrics["val_loss"]))

    def on_test_epoch_end(self):
        self._log_metrics("test")

    def configure_optimizers(self):
        h = self.hparams
        # fused: one kernel over all parameters (faster than the loop over them);
        # not under mixed precision, where Lightning refuses gradient clipping with an optimizer that unscales
        fused = not str(self.trainer.precision).endswith("-mixed")
        optimizer = torch.optim.AdamW(self.parameters(), lr=h.lr, weight_decay=h.weight_decay, fused=fused)
        total = max(1, int(self.trainer.estimated_stepping_batches))
        if h.schedule == "plateau":
            per_epoch = max(1, total // max(1, self.trainer.max_epochs or 1))
            schedule = torch.optim.lr_scheduler.LambdaLR(optimizer, WarmupPlateau(max(1, int(h.warmup * per_epoch))))
            return {"optimizer": optimizer, "lr_scheduler": {"scheduler": schedule, "interval": "step"}}
        warm = max(1, int(h.warmup * total))

        def factor(step: int) -> float:  # linear warm-up, then cosine decay to 1 % of lr
            if step < warm:
                return (step + 1) / warm
            return 0.01 + 0.99 * 0.5 * (1 + math.cos(math.pi * min(1.0, (step - warm) / max(1, total - warm))))

        schedule = torch.optim.lr_scheduler.LambdaLR(optimizer, factor)
        return {"optimizer": optimizer, "lr_scheduler": {"scheduler": schedule, "interval": "step"}}
