"""What a run folder says without loading training: its learning curve, why it stopped, whether a configuration
raises the cap it stopped at, the settings that make a run and in which a configuration differs from one, and
the mean and spread of a metric over seeds."""

from __future__ import annotations

import csv
import json
import os
from dataclasses import asdict
from pathlib import Path

import yaml

from ..config import flat_keys, graph_spec, max_time_minutes, protocol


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


#: What a run's configuration may change without making it another run: its caps (:func:`cap_raised`), where its
#: data is cached, how it is loaded or shown and how many threads compute it.
NOT_THE_RUN = ("trainer.max_epochs", "trainer.max_time", "trainer.progress_bar", "trainer.threads", "data.root",
               "data.num_workers")  # fmt: skip


def _canonical(value):
    if isinstance(value, dict):
        return {k: _canonical(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_canonical(v) for v in value]
    return int(value) if isinstance(value, float) and value.is_integer() else value


def run_settings(config: dict) -> dict:
    """The settings that make a run, as dotted keys: ``config`` with its protocol and small-world spec resolved
    (a regime table file by its values) and whole numbers as integers, so that a spelled-out default
    (``graph.varphi=3``, the protocol's own loss weights) is the same run; flattened, less :data:`NOT_THE_RUN`."""
    resolved = dict(config)
    if "protocol" in config:
        resolved["protocol"] = asdict(protocol(config))
    if "graph" in config:
        resolved["graph"] = graph_spec(config).to_dict()
    return {k: _canonical(v) for k, v in flat_keys(resolved).items() if k not in NOT_THE_RUN}


#: Settings naming a file or folder: a run compares them as seen from its folder, so that the folder, cloned or
#: moved with its data beside it, is still the same run.
PATH_SETTINGS = ("data.raw", "model.init_from")


def _trained_in(run: Path) -> Path:
    """Where the finished ``run`` was when it trained (its ``test.json`` names its checkpoint), else ``run``."""
    summary = run / "test.json"
    checkpoint = json.loads(summary.read_text()).get("checkpoint") if summary.is_file() else None
    return Path(checkpoint).parent.parent if checkpoint else run


def _paths_from(settings: dict, folder: Path, run: Path) -> dict:
    """``settings`` with each of :data:`PATH_SETTINGS` relative to the run folder: an absolute path as seen from
    ``folder`` (where the run was when the path was written), a relative one (from the working directory) as
    seen from ``run``."""
    out = dict(settings)
    for key in PATH_SETTINGS:
        value = settings.get(key)
        if value is not None:
            out[key] = os.path.relpath(value, folder) if os.path.isabs(value) else os.path.relpath(value, run)
    return out


def config_changes(config: dict, run: str | Path) -> list[str]:
    """The settings (dotted keys) in which ``config`` differs from the run it names, the ``config.yaml`` in the
    folder ``run`` (none without one), leaving out :data:`NOT_THE_RUN` and comparing :data:`PATH_SETTINGS` as
    seen from the run folder: a run folder trained under other settings, e.g. before a default changed, is not
    that run."""
    run = Path(run)
    path = run / "config.yaml"
    if not path.is_file():
        return []
    old = _paths_from(run_settings(yaml.safe_load(path.read_text())), _trained_in(run), run)
    new = _paths_from(run_settings(config), run, run)
    return sorted(k for k in old.keys() | new.keys() if old.get(k) != new.get(k))


def mean_spread(values: list[float]) -> tuple[float, float]:
    """Mean and spread (half the range) of a metric over seeds."""
    return sum(values) / len(values), (max(values) - min(values)) / 2
