"""Run configurations: YAML files over documented defaults, ``key.sub=value`` overrides, strict keys.

A configuration has these sections (see :data:`DEFAULTS` and the shipped ``swift_pyg/configs/*.yaml``):
``protocol`` (a name of :data:`swift_pyg.protocol.PROTOCOLS`, or a mapping of ``name`` and fields to change: rate,
history, horizon, reported metrics, loss weights; a mapping without ``name``, such as the override
``protocol.loss_weights=[1.0,0.1,0.1]``, changes the protocol in force), ``data`` (which dataset of
:data:`swift_pyg.data.DATASETS`, its options, how scenes are cut, batch size), ``graph`` (the
:class:`~swift_pyg.smallworld.SmallWorldSpec` of E_op), ``model`` (``name`` and the keyword arguments of that
model, for SWIFT every field of :class:`~swift_pyg.models.SWIFTConfig`, so every ablation switch), ``optim``,
``trainer`` and ``seed``. A key that does not exist is an error naming it, with the closest existing key.
"""

from __future__ import annotations

import copy
import dataclasses
import difflib
import inspect
from functools import lru_cache
from pathlib import Path

import yaml

from ..data.windows import WindowConfig
from ..models.registry import MODEL_ARGUMENTS
from ..models.swift import SWIFTConfig
from ..smallworld import SmallWorldSpec
from .named import config_file
from .resolve import PROTOCOL_WINDOW, ConfigError, dataset_kind, graph_spec, protocol, regime_ovm, window_config

DEFAULTS: dict = {
    "seed": 0,
    "protocol": None,  # None: the dataset's (highway; nuscenes for nuScenes), a name, or a mapping
    # of a name and fields to change: {name: highway, fut_sec: 3}
    "data": {
        "source": "sim",  # a name of swift_pyg.data.DATASETS (sim, sumo, ngsim, commonroad, highd, interaction, ...)
        "raw": None,  # folder of raw files (file sources)
        # dataset folder (raw and processed cache); None: data_home() / source (resolve.data_root), shared by
        # every configuration of the source. A relative path in a configuration file is read from the file's folder.
        "root": None,
        "options": {},  # the dataset's own options: minutes, layout (sim, sumo), version (nuscenes), units, hz (mat)
        "window": {},  # WindowConfig fields other than the protocol's (stride_sec, neighbour_range, ...)
        "batch_size": 32,
        "num_workers": 0,
        "seed": None,  # the data's seed (split by vehicle, simulated scenarios); None: the run's seed
        "train_fraction": 1.0,  # train on this seeded, nested fraction of the training vehicles
        "rebuild": False,  # rebuild the dataset's cache (once per process and dataset folder; prepare --rebuild)
    },
    # The OVM whose stability labels the regimes (Definitions 2-4): None, the dataset's calibration; a name of
    # swift_pyg.flow.ovm.REGIME_OVMS, a mapping of OptimalVelocityModel's fields, or a .json file of them.
    "regimes": {"ovm": None},
    # The SmallWorldSpec of E_op; training labels every scene's regime first, so E_op takes its weights.
    "graph": {**SmallWorldSpec().to_dict(), "per_regime": True},
    # init_from: a training checkpoint of the same model whose weights start this run (fine-tuning)
    "model": {"name": "swift", "config": {}, "init_from": None},
    "optim": {"lr": 1e-3, "weight_decay": 1e-2, "warmup": 0.1, "schedule": "cosine"},  # or "plateau"
    "trainer": {
        "max_epochs": 30,
        "max_time": None,  # "DD:HH:MM:SS"; training stops there (checkpointed, resumable)
        "accelerator": "auto",
        "devices": 1,
        "num_nodes": 1,
        "gradient_clip_val": 1.0,
        # Lightning's precision: "bf16-mixed" trains under autocast (the fused CPU kernels then run in float32)
        "precision": "32-true",
        "patience": 5,  # early stopping on val_loss
        "limit_train_batches": None,
        "limit_val_batches": None,
        "progress_bar": True,
        "threads": None,  # CPU intra-op threads; None: auto (the free cores, swift_pyg.train.threads)
        "tensorboard": False,  # a TensorBoard log beside the CSV one (extra tensorboard)
        # any other argument of Lightning's Trainer passes through (accumulate_grad_batches, ...): LIGHTNING_OWNED
    },
}

#: Arguments of Lightning's ``Trainer`` that swift_pyg sets itself, with the key that sets them where there is one:
#: a configuration cannot pass them through.
LIGHTNING_OWNED = {"enable_progress_bar": "trainer.progress_bar", "logger": "trainer.tensorboard",
                   "strategy": "trainer.devices and trainer.num_nodes", "default_root_dir": "train --out",
                   "callbacks": None, "deterministic": None, "use_distributed_sampler": None,
                   "num_sanity_val_steps": None, "enable_model_summary": None,
                   "enable_checkpointing": None}  # fmt: skip


@lru_cache(maxsize=1)
def lightning_trainer_defaults() -> dict:
    """Lightning ``Trainer``'s arguments and their defaults (the extra ``train`` installs Lightning); read once."""
    try:
        import lightning
    except ModuleNotFoundError:
        raise ConfigError(
            "trainer keys other than swift_pyg's are Lightning Trainer arguments, checked against Lightning: "
            "pip install 'swift_pyg[train]'"
        ) from None
    parameters = inspect.signature(lightning.Trainer.__init__).parameters
    return {name: p.default for name, p in parameters.items() if name != "self"}


def _trainer_passthrough(key: str) -> dict:
    """``{key: Lightning's default}`` for a ``trainer.key`` that is not swift_pyg's but Lightning Trainer's, else
    a :class:`ConfigError` naming it (the package's own key where it sets that argument)."""
    if key in LIGHTNING_OWNED:
        owner = LIGHTNING_OWNED[key]
        raise ConfigError(f"config key 'trainer.{key}': swift_pyg sets it" + (f" (through {owner})" if owner else ""))
    defaults = lightning_trainer_defaults()
    if key not in defaults:
        known = [*DEFAULTS["trainer"], *(k for k in defaults if k not in LIGHTNING_OWNED)]  # swift_pyg's first
        score = {k: difflib.SequenceMatcher(None, key, k).ratio() for k in known}
        best = max(known, key=score.get)  # the first of the best: a tie goes to swift_pyg's key
        hint = f" (did you mean 'trainer.{best}'?)" if score[best] >= 0.6 else ""
        raise ConfigError(f"config key 'trainer.{key}' is neither swift_pyg's nor a Lightning Trainer argument{hint}")
    return {key: defaults[key]}


def _check_keys(config: dict, reference: dict, prefix: str = "") -> None:
    for key, value in config.items():
        name = f"{prefix}{key}"
        if prefix == "trainer." and key not in reference:
            _trainer_passthrough(key)
            continue
        if key not in reference:
            raise ConfigError(f"config key {name!r} does not exist{_hint(key, reference, prefix)}")
        if isinstance(reference[key], dict) and reference[key] and isinstance(value, dict):
            _check_keys(value, reference[key], name + ".")


def _hint(key: str, reference: dict, prefix: str) -> str:
    """Where a key that does not exist may belong: a field of a group of ``reference`` (SWIFT's
    ``model.config.architecture``, ...), a close spelling, or the valid keys."""
    groups = [group for group, fields in reference.items() if isinstance(fields, dict) and key in fields]
    if groups:
        return f" (it is '{prefix}{groups[0]}.{key}')"
    close = difflib.get_close_matches(key, list(reference), n=1)
    return f" (did you mean '{prefix}{close[0]}'?)" if close else f"; valid keys: {sorted(reference)}"


def _layer(base: dict, update: dict) -> dict:
    """``update`` over ``base``; a ``model.name`` other than the base's starts that model's ``model.config``
    (and ``model.init_from``) afresh, and a ``data.source`` other than the base's its ``data.options`` (the
    arguments of one model or dataset are not the next one's)."""
    for section, key, fresh in (
        ("model", "name", {"config": {}, "init_from": None}),
        ("data", "source", {"options": {}}),
    ):
        value = update.get(section, {}).get(key) if isinstance(update.get(section), dict) else None
        if value is not None and value != base[section][key]:
            base = {**base, section: {**base[section], key: value, **fresh}}
    changes = update.get("protocol")
    if isinstance(changes, dict) and "name" not in changes and not isinstance(base["protocol"], dict):
        # fields of the protocol in force (``protocol.loss_weights=[1, 0.1, 0.1]``): the name stays
        base = {**base, "protocol": {"name": base["protocol"] or dataset_kind(base).protocol}}
    return _merge(base, update)


def _merge(base: dict, update: dict) -> dict:
    out = copy.deepcopy(base)
    for key, value in update.items():
        out[key] = _merge(out[key], value) if isinstance(out.get(key), dict) and isinstance(value, dict) else value
    return out


def flat_keys(config: dict, prefix: str = "") -> dict:
    """A nested configuration as dotted keys (``{"a": {"b": 1}}`` -> ``{"a.b": 1}``); an empty mapping is a value."""
    out = {}
    for key, value in config.items():
        name = f"{prefix}{key}"
        out.update(flat_keys(value, f"{name}.") if isinstance(value, dict) and value else {name: value})
    return out


def _field_names(cls) -> dict:
    return {f.name: None for f in dataclasses.fields(cls)}


#: Settings that count things: whole numbers of at least this much.
COUNTS = {"seed": 0, "data.batch_size": 1, "data.num_workers": 0, "trainer.max_epochs": 1, "trainer.devices": 1,
          "trainer.num_nodes": 1, "trainer.patience": 0}  # fmt: skip


def _check_values(config: dict, reference: dict = DEFAULTS, prefix: str = "") -> None:
    """Every value of a key whose default is a number or a switch has that type (a whole number where the
    default is one, a number where it is a float, true / false where it is a switch; a Lightning Trainer argument
    passed through against Lightning's default), and :data:`COUNTS` their least value; the error names the key
    and the value."""
    if prefix == "trainer.":
        for key in set(config) - set(reference):
            reference = {**reference, **_trainer_passthrough(key)}
    for key, default in reference.items():
        name, value = f"{prefix}{key}", config.get(key)
        if isinstance(default, dict) and default:
            if isinstance(value, dict):
                _check_values(value, default, name + ".")
            continue
        if value is None or default is None:
            continue
        if isinstance(default, bool):
            ok = isinstance(value, bool)
        elif isinstance(default, int):
            ok = isinstance(value, int) and not isinstance(value, bool)
        elif isinstance(default, float):
            ok = isinstance(value, (int, float)) and not isinstance(value, bool)
        else:
            continue
        if not ok:
            kind = {bool: "true or false", int: "a whole number", float: "a number"}[type(default)]
            raise ConfigError(f"config key {name!r}: {value!r} is not {kind}")
        if name in COUNTS and value < COUNTS[name]:
            raise ConfigError(f"config key {name!r}: {value!r} is less than {COUNTS[name]}")


def _swift_config(config: dict):
    """SWIFT's configuration groups, built (their fields checked) where the model is SWIFT."""
    if config["model"]["name"] == "swift":
        SWIFTConfig.from_dict(config["model"]["config"])


def validate(config: dict) -> dict:
    """Check every key (sections, window fields, the model's arguments) and the type of every numeric or switch
    value; returns ``config``."""
    _check_keys(config, DEFAULTS)
    _check_values(config)
    window = {k: None for k in _field_names(WindowConfig) if k not in PROTOCOL_WINDOW}
    _check_keys(config["data"]["window"], window, "data.window.")
    kind = dataset_kind(config)
    for key in config["data"]["options"]:
        if key not in kind.options:
            raise ConfigError(
                f"config key 'data.options.{key}': dataset {config['data']['source']!r} takes the "
                f"options {list(kind.options)}"
            )
    checks = (
        ("protocol", protocol),
        ("graph", graph_spec),
        ("regimes.ovm", regime_ovm),
        ("data.window", window_config),
    )
    for key, build in checks:
        try:
            build(config)
        except ConfigError:
            raise
        except (ValueError, TypeError) as error:
            raise ConfigError(f"config key {key!r}: {error}") from error
    name = config["model"]["name"]
    if name not in MODEL_ARGUMENTS:
        raise ConfigError(f"config key 'model.name': unknown model {name!r}; one of {sorted(MODEL_ARGUMENTS)}")
    _check_keys(config["model"]["config"], MODEL_ARGUMENTS[name], "model.config.")
    try:
        _swift_config(config)
    except (ValueError, TypeError) as error:
        raise ConfigError(f"config key 'model.config': {error}") from error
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


#: Settings naming a file or folder: written relative in a configuration file, they are read from the file's folder.
FILE_RELATIVE = (("data", "raw"), ("data", "root"))


def load_config(path: str | Path | list | tuple | None = None, overrides=()) -> dict:
    """DEFAULTS, then the configuration file(s) ``path`` names in order (paths, or names of the shipped
    configurations, :func:`~swift_pyg.config.named.config_file`: a dataset's, then a model's), then each override;
    validated. A relative ``data.raw`` or ``data.root`` in a file is read from that file's folder; in an override,
    from the working directory."""
    config = copy.deepcopy(DEFAULTS)
    paths = [] if path is None else [path] if isinstance(path, (str, Path)) else list(path)
    for file in map(config_file, paths):
        if not file.is_file():
            raise ConfigError(f"config file {str(file)!r} does not exist")
        try:
            loaded = yaml.safe_load(file.read_text()) or {}
        except yaml.YAMLError as error:
            raise ConfigError(f"config file {str(file)!r} is not valid YAML: {error}") from error
        if not isinstance(loaded, dict):
            raise ConfigError(f"config file {str(file)!r} must hold a mapping of sections")
        _check_keys(loaded, DEFAULTS)
        for section, key in FILE_RELATIVE:
            value = loaded.get(section, {}).get(key) if isinstance(loaded.get(section), dict) else None
            if isinstance(value, str):  # ~ expanded; a relative path from the file's folder
                loaded[section][key] = str(file.resolve().parent / Path(value).expanduser())
        config = _layer(config, loaded)
    return apply_overrides(config, overrides)


def apply_overrides(config: dict, overrides=()) -> dict:
    """``config`` with each ``key.sub=value`` override applied; validated."""
    for text in overrides:
        update = parse_override(text)
        _check_keys(update, DEFAULTS)
        config = _layer(config, update)
    return validate(config)


def max_time(minutes: float) -> str:
    """``trainer.max_time`` (``DD:HH:MM:SS``) of a budget in minutes."""
    seconds = int(minutes * 60)
    return f"{seconds // 86400:02d}:{seconds % 86400 // 3600:02d}:{seconds % 3600 // 60:02d}:{seconds % 60:02d}"


def max_time_minutes(text: str | None) -> float:
    """The budget in minutes of a ``trainer.max_time`` (``DD:HH:MM:SS``; ``None``: no budget, infinite)."""
    if not text:
        return float("inf")
    days, hours, minutes, seconds = (int(x) for x in str(text).split(":"))
    return days * 1440 + hours * 60 + minutes + seconds / 60
