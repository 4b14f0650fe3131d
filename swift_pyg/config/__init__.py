"""Run configurations: the schema and its defaults (:mod:`.schema`), what a configuration resolves to
(:mod:`.resolve`: protocol, window, regime OVM, graph spec, data seed) and its datasets (:mod:`.datasets`).
See ``docs/configuration.md``."""

from .datasets import dataset_from_config, pre_transform, transfer_dataset
from .resolve import (
    PROTOCOL_WINDOW,
    ConfigError,
    data_seed,
    dataset_kind,
    graph_spec,
    protocol,
    regime_ovm,
    window_config,
)
from .schema import (
    DEFAULTS,
    apply_overrides,
    flat_keys,
    load_config,
    max_time,
    max_time_minutes,
    parse_override,
    validate,
)

__all__ = [
    "DEFAULTS",
    "PROTOCOL_WINDOW",
    "ConfigError",
    "apply_overrides",
    "data_seed",
    "dataset_from_config",
    "dataset_kind",
    "flat_keys",
    "graph_spec",
    "load_config",
    "max_time",
    "max_time_minutes",
    "parse_override",
    "pre_transform",
    "protocol",
    "regime_ovm",
    "transfer_dataset",
    "validate",
    "window_config",
]
