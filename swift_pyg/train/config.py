"""Run configurations: YAML files over documented defaults, ``key.sub=value`` overrides, strict keys.

A configuration has five sections (see :data:`DEFAULTS` and ``configs/*.yaml``): ``data`` (which dataset,
how scenes are cut, batch size), ``model`` (``name`` and the keyword arguments of that model, for SWIFT
every field of :class:`~swift_pyg.models.SWIFTConfig`, so every ablation switch), ``optim``, ``trainer``
and ``seed``. A key that does not exist is an error naming it, with the closest existing key.
"""
from __future__ import annotations

import copy
import dataclasses
import difflib
from pathlib import Path

import yaml

from ..data.windows import WindowConfig
from .models import MODEL_ARGUMENTS

DEFAULTS: dict = {
    "seed": 0,
    "data": {
        "source": "sim",          # sim (built-in simulator), sumo; ngsim, commonroad, highd, mat (files in data.raw)
        "raw": None,              # folder of raw files (file sources)
        "root": "data/sim",       # dataset folder (processed cache)
        "minutes": 10.0,          # simulated minutes per regime scenario (sources sim, sumo)
        "window": {},             # WindowConfig fields (hz, hist_sec, fut_sec, stride_sec, neighbour_range, ...)
        "per_regime_graph": True,  # E_op with alpha, beta of each scene's regime (else the defaults)
        "varphi": 3.0,            # cost exponent of E_op
        "batch_size": 32,
        "num_workers": 0,
    },
    "model": {"name": "swift", "config": {}},
    "optim": {"lr": 1e-3, "weight_decay": 1e-2, "warmup": 0.1},
    "trainer": {
        "max_epochs": 30,
        "max_time": None,          # "DD:HH:MM:SS"; training stops there (checkpointed, resumable)
        "accelerator": "auto",
        "devices": 1,
        "num_nodes": 1,
        "gradient_clip_val": 1.0,
        # Lightning's precision: "bf16-mixed" trains under autocast (the fused CPU kernels then run in float32;
        # on this project's 2-core CPU a SWIFT step took 523 against 434 ms in "32-true").
        "precision": "32-true",
        "patience": 5,             # early stopping on val_loss
        "limit_train_batches": None,
        "limit_val_batches": None,
        "checkpoint_every_n_steps": None,  # besides every epoch end
        "progress_bar": True,
    },
}


class ConfigError(ValueError):
    """A configuration file or override that cannot be used; the message names the key."""


def _check_keys(config: dict, reference: dict, prefix: str = "") -> None:
    for key, value in config.items():
        name = f"{prefix}{key}"
        if key not in reference:
            close = difflib.get_close_matches(key, list(reference), n=1)
            hint = f" (did you mean '{prefix}{close[0]}'?)" if close else f"; valid keys: {sorted(reference)}"
            raise ConfigError(f"config key {name!r} does not exist{hint}")
        if isinstance(reference[key], dict) and reference[key] and isinstance(value, dict):
            _check_keys(value, reference[key], name + ".")


def _merge(base: dict, update: dict) -> dict:
    out = copy.deepcopy(base)
    for key, value in update.items():
        out[key] = _merge(out[key], value) if isinstance(out.get(key), dict) and isinstance(value, dict) else value
    return out


def _field_names(cls) -> dict:
    return {f.name: None for f in dataclasses.fields(cls)}


def validate(config: dict) -> dict:
    """Check every key (sections, window fields, the model's arguments); returns ``config``."""
    _check_keys(config, DEFAULTS)
    _check_keys(config["data"]["window"], _field_names(WindowConfig), "data.window.")
    name = config["model"]["name"]
    if name not in MODEL_ARGUMENTS:
        raise ConfigError(f"config key 'model.name': unknown model {name!r}; one of {sorted(MODEL_ARGUMENTS)}")
    _check_keys(config["model"]["config"], MODEL_ARGUMENTS[name], "model.config.")
    return config


def parse_override(text: str) -> dict:
    """``"a.b.c=value"`` -> ``{"a": {"b": {"c": value}}}`` (the value read as YAML: 3, 1e-3, true, [1, 2])."""
    if "=" not in text:
        raise ConfigError(f"override {text!r} is not of the form key.sub=value")
    key, value = text.split("=", 1)
    out: dict = {}
    node = out
    parts = key.strip().split(".")
    for part in parts[:-1]:
        node = node.setdefault(part, {})
    node[parts[-1]] = _scalar(value)
    return out


def _scalar(text: str):
    """A value as YAML reads it, with ``1e-3`` a float (YAML 1.1 wants ``1.0e-3``)."""
    if not text.strip():
        return None
    value = yaml.safe_load(text)
    if isinstance(value, str):
        try:
            return float(value)
        except ValueError:
            return value
    return value


def load_config(path: str | Path | None = None, overrides=()) -> dict:
    """DEFAULTS, then the YAML file at ``path`` (if any), then each override; validated."""
    config = copy.deepcopy(DEFAULTS)
    if path is not None:
        path = Path(path)
        if not path.is_file():
            raise ConfigError(f"config file {str(path)!r} does not exist")
        try:
            loaded = yaml.safe_load(path.read_text()) or {}
        except yaml.YAMLError as error:
            raise ConfigError(f"config file {str(path)!r} is not valid YAML: {error}") from error
        if not isinstance(loaded, dict):
            raise ConfigError(f"config file {str(path)!r} must hold a mapping of sections")
        _check_keys(loaded, DEFAULTS)
        config = _merge(config, loaded)
    return apply_overrides(config, overrides)


def apply_overrides(config: dict, overrides=()) -> dict:
    """``config`` with each ``key.sub=value`` override applied; validated."""
    for text in overrides:
        update = parse_override(text)
        _check_keys(update, DEFAULTS)
        config = _merge(config, update)
    return validate(config)


def max_time(minutes: float) -> str:
    """``trainer.max_time`` (``DD:HH:MM:SS``) of a budget in minutes."""
    seconds = int(minutes * 60)
    return f"{seconds // 86400:02d}:{seconds % 86400 // 3600:02d}:{seconds % 3600 // 60:02d}:{seconds % 60:02d}"


def window_config(config: dict) -> WindowConfig:
    return WindowConfig(**config["data"]["window"])
