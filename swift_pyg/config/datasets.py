"""The datasets of a run configuration (no Lightning needed): ``prepare``, ``train``, ``evaluate``, ``predict``
and ``report`` all read them through :func:`dataset_from_config`, so they share one cache. What the
configuration resolves to (protocol, window, regime OVM, graph spec, seed) comes from :mod:`.resolve`; the
registry (:func:`swift_pyg.data.make_dataset`) receives the answers and calls nothing back."""

from __future__ import annotations

from dataclasses import asdict
from pathlib import Path

from torch_geometric.transforms import Compose

from ..data import make_dataset
from ..data.registry import DatasetRequestError
from ..flow import FlowRegimeLabel
from ..smallworld import SmallWorldGraph
from . import resolve
from .resolve import ConfigError
from .schema import validate


def pre_transform(config: dict) -> Compose:
    """Regime labels (the configuration's regime OVM) and E_op (the learner's target, built by the
    configuration's graph spec), cached once; both are in the cache key."""
    return Compose([FlowRegimeLabel(resolve.regime_ovm(config)), SmallWorldGraph(resolve.graph_spec(config))])


#: The dataset folders (root, source) whose cache this process rebuilt for ``data.rebuild``.
_REBUILT: set[tuple[str, str]] = set()


def dataset_from_config(config: dict, split: str, log: bool = True):
    """The ``split`` of the configuration's dataset (``data.source`` of :data:`swift_pyg.data.DATASETS`), with
    the protocol's windows and the pre-transform of :func:`pre_transform`: the cache ``swift-pyg prepare``
    builds and ``train``, ``evaluate``, ``predict`` and ``report`` read."""
    data = config["data"]
    resolve.dataset_kind(config)  # an unknown source is an error naming the key
    if data["raw"] is not None and not Path(data["raw"]).is_dir():  # never created from a typo
        raise ConfigError(f"config key 'data.raw': {data['raw']!r} is not a folder")
    root = resolve.data_root(config)
    folder = (str(root.resolve()), data["source"])
    rebuild = bool(data["rebuild"]) and folder not in _REBUILT
    if rebuild:
        _REBUILT.add(folder)
    try:
        return make_dataset(
            data["source"],
            str(root),
            split,
            raw=data["raw"],
            options=data["options"],
            seed=resolve.data_seed(config),
            train_fraction=data["train_fraction"],
            config=resolve.window_config(config),
            pre_transform=pre_transform(config),
            force_reload=rebuild,
            log=log,
        )
    except DatasetRequestError as error:
        raise ConfigError(f"config key 'data': {error}") from error


def transfer_dataset(config: dict, other: dict, split: str = "all", log: bool = False):
    """The ``split`` of the dataset of configuration ``other``, cut and labelled as ``config``'s data is, for
    cross-set evaluation of a model trained on ``config``: its protocol, scene extent, regime OVM and
    E_op spec (``other`` gives the source, raw folder, options and cache root). The default split ``"all"``
    holds every window."""
    other = {**other, "data": dict(other["data"])}
    other["protocol"] = config["protocol"] or resolve.protocol(config).name
    other["data"]["window"] = {
        k: v for k, v in asdict(resolve.window_config(config)).items() if k not in resolve.PROTOCOL_WINDOW
    }
    other["regimes"] = {"ovm": config["regimes"]["ovm"] or resolve.dataset_kind(config).regime_ovm}
    other["graph"] = config["graph"]
    return dataset_from_config(validate(other), split, log=log)
