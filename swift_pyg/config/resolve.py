"""What a run configuration resolves to: its dataset kind, evaluation protocol, scene window, regime OVM, small-world
graph spec and data seed. Every part of the package that needs one of them reads it here; nothing here calls back
into the loaders (:mod:`.datasets` builds the dataset from these answers)."""

from __future__ import annotations

import os
from pathlib import Path

from ..data import DATASETS
from ..data.registry import DatasetKind
from ..data.windows import WindowConfig
from ..flow import OptimalVelocityModel
from ..protocol import Protocol, resolve_protocol
from ..smallworld import SmallWorldSpec

#: Window fields the protocol owns (rate, history, horizon).
PROTOCOL_WINDOW = ("hz", "hist_sec", "fut_sec")


class ConfigError(ValueError):
    """A configuration file or override that cannot be used; the message names the key."""


def dataset_kind(config: dict) -> DatasetKind:
    """The :class:`~swift_pyg.data.registry.DatasetKind` of ``data.source``."""
    source = config["data"]["source"]
    if source not in DATASETS:
        raise ConfigError(f"config key 'data.source': {source!r} is not one of {sorted(DATASETS)}")
    return DATASETS[source]


def protocol(config: dict) -> Protocol:
    """The configuration's evaluation protocol (``protocol``, else the dataset's)."""
    return resolve_protocol(config["protocol"] or dataset_kind(config).protocol)


def regime_ovm(config: dict) -> OptimalVelocityModel:
    """The regime OVM that labels the configuration's flow regimes (``regimes.ovm``, else the dataset's)."""
    return OptimalVelocityModel.named(config["regimes"]["ovm"] or dataset_kind(config).regime_ovm)


def graph_spec(config: dict) -> SmallWorldSpec:
    """The configuration's small-world graph spec."""
    return SmallWorldSpec.from_dict(config["graph"])


#: The environment variable that moves the default dataset folder (:func:`data_root`).
DATA_HOME_VARIABLE = "SWIFT_PYG_DATA"


def data_home() -> Path:
    """Where datasets are cached when a configuration names no ``data.root``: ``$SWIFT_PYG_DATA``, else
    ``$XDG_CACHE_HOME/swift_pyg`` (``~/.cache/swift_pyg``). Never the working directory: a command writes there
    only what the user names."""
    if os.environ.get(DATA_HOME_VARIABLE):
        return Path(os.environ[DATA_HOME_VARIABLE]).expanduser()
    return Path(os.environ.get("XDG_CACHE_HOME") or Path.home() / ".cache").expanduser() / "swift_pyg"


def data_root(config: dict) -> Path:
    """The dataset folder (raw and processed cache) of the configuration: ``data.root``, else
    ``data_home() / data.source``. The caches in it are keyed by every setting and the raw files' content, so one
    folder serves every configuration of a source (``prepare``, ``train``, ``evaluate`` share it)."""
    root = config["data"]["root"]
    return Path(root) if root is not None else data_home() / config["data"]["source"]


def data_seed(config: dict) -> int:
    """The seed of the configuration's data (its split and simulated scenarios): ``data.seed``, else ``seed``."""
    return config["seed"] if config["data"]["seed"] is None else config["data"]["seed"]


def window_config(config: dict) -> WindowConfig:
    """How the configuration's scenes are cut: the protocol's rate, history and horizon, and ``data.window``."""
    p = protocol(config)
    cutting = {**dataset_kind(config).window, **config["data"]["window"]}
    return WindowConfig(hz=p.hz, hist_sec=p.hist_sec, fut_sec=p.fut_sec, **cutting)
