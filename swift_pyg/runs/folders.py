"""What a run folder says without loading training: its learning curve, why it stopped, whether a configuration
raises the cap it stopped at (the settings that make a run are :mod:`swift_pyg.config.settings`'), and the mean
and spread of a metric over seeds."""

from __future__ import annotations

import csv
import json
from pathlib import Path

import yaml

from ..config import max_time_minutes


def learning_curve(run: str | Path) -> list[dict]:
    """Validation RMSE at 5 s and loss per epoch with the training minutes so far, from the run's CSV logs (a
    resumed run continues in a new log version; the last row of an epoch wins)."""
    rows = {}
    logs = Path(run) / "logs"
    for path in sorted(logs.glob("version_*/metrics.csv"), key=lambda p: int(p.parent.name[8:])):
        with open(path) as f:
            for row in csv.DictReader(f):
                if row.get("val_rmse_5s") and row.get("minutes"):
                    rows[int(row["epoch"])] = {
                        "epoch": int(row["epoch"]) + 1,
                        "minutes": float(row["minutes"]),
                        "val_rmse_5s": float(row["val_rmse_5s"]),
                        "val_loss": float(row["val_loss"]),
                    }
    return [rows[k] for k in sorted(rows)]


def _stop(run: Path) -> tuple[str, dict]:
    """:func:`stopped_by`'s answer and the trainer section of the run's ``config.yaml`` (empty without one)."""
    if not (run / "config.yaml").is_file() or not (run / "test.json").is_file():
        return "-", {}
    trainer = yaml.safe_load((run / "config.yaml").read_text())["trainer"]
    done = json.loads((run / "test.json").read_text())
    if done["epochs"] >= trainer["max_epochs"]:
        return "epoch cap", trainer
    if done["minutes"] >= 0.99 * max_time_minutes(trainer.get("max_time")):
        return "wall-clock cap", trainer
    return "early stopping", trainer


def stopped_by(run: str | Path) -> str:
    """Why the finished ``run`` stopped: ``"epoch cap"``, ``"wall-clock cap"`` or ``"early stopping"`` (its
    ``config.yaml`` caps against its ``test.json`` epochs and minutes); ``"-"`` for a run without training."""
    return _stop(Path(run))[0]


def cap_raised(config: dict, run: str | Path) -> bool:
    """Whether the finished ``run`` stopped at a cap that ``config`` raises, so that it can train on."""
    reason, old = _stop(Path(run))
    new = config["trainer"]
    if reason == "epoch cap":
        return new["max_epochs"] > old["max_epochs"]
    if reason == "wall-clock cap":
        return max_time_minutes(new.get("max_time")) > max_time_minutes(old.get("max_time"))
    return False


def mean_spread(values: list[float]) -> tuple[float, float]:
    """Mean and spread (half the range) of a metric over seeds."""
    return sum(values) / len(values), (max(values) - min(values)) / 2
