"""The LightningModule around any model of :mod:`swift_pyg.models`."""
from __future__ import annotations

import math

import lightning as L
import torch
from torch import Tensor

from ..models import modes
from .metrics import trajectory_metrics
from .models import build_model

HORIZONS = (1, 2, 3, 4, 5)


class TrajectoryModule(L.LightningModule):
    """Trains and evaluates ``model`` (a name of :data:`~swift_pyg.train.models.MODEL_ARGUMENTS`).

    The loss is the model's own (``model.loss(batch, out)["total"]``, for SWIFT the paper's
    lambda_a L_a + lambda_b L_b + lambda_c L_c); AdamW, learning rate warmed up linearly over ``warmup``
    of the steps, then cosine decay to 1 %. Validation and test report ``loss``, RMSE at each horizon of
    ``HORIZONS`` (those the future reaches) and minADE / minFDE over the K modes, reduced over ranks by :mod:`.metrics`.
    Every argument is saved in the checkpoint's hyper-parameters, so :func:`~swift_pyg.train.load_model`
    rebuilds the model without this class's trainer; ``run_config`` (the whole run configuration, unused
    here) travels with it, so tools know the dataset a checkpoint was trained on.
    """

    def __init__(self, model: str = "swift", model_config: dict | None = None, horizon: int = 25, dt: float = 0.2,
                 lr: float = 1e-3, weight_decay: float = 1e-2, warmup: float = 0.1, k: int | None = None,
                 run_config: dict | None = None):
        super().__init__()
        self.save_hyperparameters()
        self.model = build_model(model, model_config or {}, horizon, dt)
        # the horizons of HORIZONS that the predicted future reaches
        self.horizons = [h for h in HORIZONS if round(h / dt) <= horizon] or [round(horizon * dt, 6)]
        self.metrics = torch.nn.ModuleDict({split: torch.nn.ModuleDict(
            trajectory_metrics(horizon, self.horizons, 1.0 / dt, k)) for split in ("val", "test")})

    def forward(self, batch):
        return self.model(batch)

    def _losses(self, batch, stage: str) -> tuple[dict[str, Tensor], object]:
        out = self.model(batch)
        losses = self.model.loss(batch, out)
        self.log_dict({f"{stage}_{name}" if name != "total" else f"{stage}_loss": value
                       for name, value in losses.items()}, batch_size=batch.num_graphs, sync_dist=stage != "train",
                      prog_bar=stage == "train", on_step=stage == "train", on_epoch=True)
        return losses, out

    def training_step(self, batch, batch_idx):
        return self._losses(batch, "train")[0]["total"]

    def _evaluation_step(self, batch, split: str):
        _, out = self._losses(batch, split)
        trajectory, prob = modes(out)
        t = batch.target_mask
        for metric in self.metrics[split].values():
            metric.update(trajectory[t], prob[t], batch.y[t], batch.y_mask[t])

    def validation_step(self, batch, batch_idx):
        self._evaluation_step(batch, "val")

    def test_step(self, batch, batch_idx):
        self._evaluation_step(batch, "test")

    def _log_metrics(self, split: str):
        metrics = self.metrics[split]
        rmse = metrics["rmse"].compute()
        values = {f"{split}_rmse_{h:g}s": rmse[i] for i, h in enumerate(self.horizons)}
        values[f"{split}_min_ade"], values[f"{split}_min_fde"] = metrics["min_ade"].compute(), metrics["min_fde"].compute()
        self.log_dict({k: v.float() for k, v in values.items()})
        for metric in metrics.values():
            metric.reset()

    def on_validation_epoch_end(self):
        self._log_metrics("val")

    def on_test_epoch_end(self):
        self._log_metrics("test")

    def configure_optimizers(self):
        h = self.hparams
        # fused: one kernel over all parameters (measured 1.8 ms against 9.3 ms per step for SWIFT's on this CPU);
        # not under mixed precision, where Lightning refuses gradient clipping with an optimizer that unscales
        fused = not str(self.trainer.precision).endswith("-mixed")
        optimizer = torch.optim.AdamW(self.parameters(), lr=h.lr, weight_decay=h.weight_decay, fused=fused)
        total = max(1, int(self.trainer.estimated_stepping_batches))
        warm = max(1, int(h.warmup * total))

        def factor(step: int) -> float:  # linear warm-up, then cosine decay to 1 % of lr
            if step < warm:
                return (step + 1) / warm
            return 0.01 + 0.99 * 0.5 * (1 + math.cos(math.pi * min(1.0, (step - warm) / max(1, total - warm))))
        schedule = torch.optim.lr_scheduler.LambdaLR(optimizer, factor)
        return {"optimizer": optimizer, "lr_scheduler": {"scheduler": schedule, "interval": "step"}}
