"""Training checkpoints: what :class:`~swift_pyg.train.TrajectoryModule` stamps into them, how a model is loaded
from one without Lightning's trainer, and what one holds (``swift-pyg inspect``).

A checkpoint is Lightning's file with ``hyper_parameters`` (the module's arguments: ``model``, ``model_config``,
``protocol``, ``graph``, the optimizer's and ``run_config``, the whole run configuration), ``state_dict`` and
``swift_pyg_format`` (:data:`FORMAT_VERSION`). There is one format: before 1.0 a changed format is an error
naming both versions, never an upgrade (the CHANGELOG records each change).
"""

from __future__ import annotations

from pathlib import Path

import torch

from .config import apply_overrides, flat_keys, load_config
from .models.registry import build_model
from .protocol import resolve_protocol
from .smallworld import SmallWorldSpec

#: The format of the checkpoints this package writes and reads (``checkpoint["swift_pyg_format"]``).
FORMAT_VERSION = 1


def stamp(checkpoint: dict) -> None:
    """Mark a checkpoint being saved with :data:`FORMAT_VERSION` (``LightningModule.on_save_checkpoint``)."""
    checkpoint["swift_pyg_format"] = FORMAT_VERSION


def read_checkpoint(path: str | Path, map_location: str | torch.device = "cpu") -> dict:
    """The content of a swift-pyg checkpoint of this format, loaded weights-only (a crafted file is refused
    before anything in it runs); any other file is an error naming it (and, for a checkpoint of another format,
    both versions)."""
    path = Path(path)
    if not path.is_file():
        raise FileNotFoundError(f"checkpoint {str(path)!r} does not exist")
    try:
        state = torch.load(path, map_location=map_location, weights_only=True)
    except Exception as error:  # noqa: BLE001 - a truncated, foreign or unsafe file
        raise ValueError(f"checkpoint {str(path)!r} cannot be read: {error}") from error
    if not isinstance(state, dict) or "hyper_parameters" not in state or "state_dict" not in state:
        raise ValueError(f"{str(path)!r} is not a swift-pyg training checkpoint (no hyper_parameters / state_dict)")
    version = state.get("swift_pyg_format")
    if version != FORMAT_VERSION:
        raise ValueError(
            f"checkpoint {str(path)!r} has format {version}; this swift_pyg reads format {FORMAT_VERSION} only "
            "(no compatibility before 1.0: retrain it, or use the swift_pyg that wrote it; see CHANGELOG.md)"
        )
    return state


def load_model(path: str | Path, map_location: str | torch.device = "cpu") -> tuple[torch.nn.Module, dict]:
    """The model of a training checkpoint (in eval mode) and its hyper-parameters."""
    state = read_checkpoint(path, map_location)
    h = dict(state["hyper_parameters"])
    model = build_model(h["model"], h["model_config"] or {}, resolve_protocol(h["protocol"]),
                        SmallWorldSpec.from_dict(h["graph"]))  # fmt: skip
    weights = {k.removeprefix("model."): v for k, v in state["state_dict"].items() if k.startswith("model.")}
    try:
        model.load_state_dict(weights)
    except RuntimeError as error:
        raise ValueError(f"checkpoint {str(path)!r} does not fit the model it names ({h['model']}): {error}") from error
    return model.to(map_location).eval(), h


def load_run(path: str | Path, config_path=None, overrides=()) -> tuple[torch.nn.Module, dict, dict | None]:
    """Model, hyper-parameters and run configuration of a checkpoint: the configuration it was trained with, or
    ``config_path`` (which must agree with it on the model), with the overrides applied."""
    model, hparams = load_model(path)
    config = hparams.get("run_config")
    if not config_path:
        return model, hparams, None if config is None else apply_overrides(config, overrides)
    given = load_config(config_path, overrides)
    if config is not None and given["model"] != config["model"]:
        ours, theirs = flat_keys(config["model"]["config"]), flat_keys(given["model"]["config"])
        diff = sorted(k for k in set(ours) | set(theirs) if ours.get(k) != theirs.get(k))
        raise ValueError(
            f"checkpoint {path} was trained with another model configuration than {config_path} (model.name "
            f"{config['model']['name']!r} vs {given['model']['name']!r}; differing model.config keys: {diff})"
        )
    return model, hparams, given


def best_checkpoint(run: str | Path) -> Path:
    """The checkpoint of a run folder to evaluate: ``best.ckpt`` (lowest ``val_loss``), else ``last.ckpt``."""
    best = Path(run) / "checkpoints" / "best.ckpt"
    return best if best.is_file() else Path(run) / "checkpoints" / "last.ckpt"


def inspect_checkpoint(path: str | Path) -> dict:
    """What a checkpoint holds: its format, model, its configuration, protocol, epoch and step, the numbers in the
    model's state (``weights``: parameters and buffers) and the dataset it was trained on (``swift-pyg inspect``)."""
    state = read_checkpoint(path)
    h = state["hyper_parameters"]
    weights = [v for k, v in state["state_dict"].items() if k.startswith("model.")]
    data = (h.get("run_config") or {}).get("data", {})
    return {
        "checkpoint": str(path),
        "format": state["swift_pyg_format"],
        "model": h["model"],
        "model_config": h["model_config"] or {},
        "protocol": h["protocol"],
        "epoch": state.get("epoch"),
        "global_step": state.get("global_step"),
        "weights": int(sum(w.numel() for w in weights)),
        "data": {k: data.get(k) for k in ("source", "raw", "options", "window")} if data else None,
    }
