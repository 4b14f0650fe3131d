"""The settings that make a run: a configuration less what may change without making it another run (its caps,
where its data is cached, how it is shown), resolved and compared as seen from the run's folder. The run ledger
tells runs apart by them, and ``train --resume`` refuses to continue a run under other settings."""

from __future__ import annotations

import json
import os
from dataclasses import asdict
from pathlib import Path

import yaml

from ..models.registry import model_arguments
from .resolve import PROTOCOL_WINDOW, graph_spec, protocol, window_config
from .schema import flat_keys

#: What a run's configuration may change without making it another run: its caps (a raised cap trains a finished
#: run on: :func:`swift_pyg.runs.folders.cap_raised`), where its data is cached, how it is loaded or shown and how
#: many threads compute it.
NOT_THE_RUN = ("trainer.max_epochs", "trainer.max_time", "trainer.progress_bar", "trainer.threads",
               "trainer.tensorboard", "data.root", "data.num_workers", "data.rebuild")  # fmt: skip


def _canonical(value):
    if isinstance(value, dict):
        return {k: _canonical(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_canonical(v) for v in value]
    return int(value) if isinstance(value, float) and value.is_integer() else value


def run_settings(config: dict) -> dict:
    """The settings that make a run, as dotted keys: ``config`` with its protocol, scene window, model arguments
    and small-world spec resolved (a regime table file by its values, every default spelled out) and whole numbers
    as integers, so that a spelled-out default (``graph.varphi=3``, ``model.config.architecture.hidden=64``, the
    protocol's own loss weights) is the same run; flattened, less :data:`NOT_THE_RUN`."""
    resolved = dict(config)
    if "protocol" in config:
        resolved["protocol"] = asdict(p := protocol(config))
        window = asdict(window_config(config))
        resolved["data"] = {**config["data"], "window": {k: v for k, v in window.items() if k not in PROTOCOL_WINDOW}}
        model = config["model"]
        resolved["model"] = {**model, "config": model_arguments(model["name"], model["config"], p)}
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
    try:
        old = _paths_from(run_settings(yaml.safe_load(path.read_text())), _trained_in(run), run)
    except (ValueError, TypeError, KeyError, yaml.YAMLError) as error:  # another version's or a damaged file
        return [f"{path} (its settings cannot be resolved: {error})"]
    new = _paths_from(run_settings(config), run, run)
    return sorted(k for k in old.keys() | new.keys() if old.get(k) != new.get(k))
