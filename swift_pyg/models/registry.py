"""The models a run can name (``model.name`` of a configuration) and how they are built."""

from __future__ import annotations

import dataclasses
import inspect

from torch import nn

from ..protocol import Protocol
from ..smallworld import SmallWorldSpec
from .baselines import ConstantVelocity, LSTMBaseline, MLPBaseline
from .swift import SWIFT, SWIFT_GROUPS, SWIFTConfig

#: SWIFTConfig fields a run sets from its protocol, not from ``model.config``: (group, field).
FROM_PROTOCOL = (("loss", "protocol"),)


def _init_arguments(cls) -> dict:
    return {name: None for name in inspect.signature(cls.__init__).parameters if name != "self"}


MODEL_ARGUMENTS = {
    "swift": {
        name: {f.name: None for f in dataclasses.fields(group) if (name, f.name) not in FROM_PROTOCOL}
        for name, group in SWIFT_GROUPS.items()
    },
    "lstm": _init_arguments(LSTMBaseline),
    "mlp": _init_arguments(MLPBaseline),
    "constant_velocity": _init_arguments(ConstantVelocity),
}
#: The models without parameters: nothing to train, no checkpoint to load.
WITHOUT_WEIGHTS = frozenset({"constant_velocity"})


def _horizon(arguments: dict, protocol: Protocol, key: str) -> None:
    """Set the model's horizon to the protocol's future steps; another given one is an error naming ``key``."""
    if arguments.setdefault("horizon", protocol.fut_steps) != protocol.fut_steps:
        raise ValueError(f"{key}={arguments['horizon']} but the protocol has {protocol.fut_steps} future steps")


def build_model(name: str, config: dict, protocol: Protocol, graph: SmallWorldSpec | None = None) -> nn.Module:
    """The model ``name`` with ``config``, predicting the protocol's future (its steps of ``1 / hz`` s); SWIFT
    also takes the protocol's loss (and its loss weights unless ``config`` sets them) and the graph spec."""
    if name == "swift":
        unknown = sorted(set(config) - set(SWIFT_GROUPS))
        if unknown:
            raise ValueError(f"SWIFT's model.config has the groups {list(SWIFT_GROUPS)}, not {unknown}")
        groups = {group: dict(config.get(group) or {}) for group in SWIFT_GROUPS}
        _horizon(groups["architecture"], protocol, "model.config.architecture.horizon")
        loss = groups["loss"]
        loss.update(protocol=protocol.name, loss_weights=tuple(loss.get("loss_weights") or protocol.loss_weights))
        return SWIFT(SWIFTConfig.from_dict(groups), SmallWorldSpec() if graph is None else graph)
    config = dict(config)
    _horizon(config, protocol, "model.config.horizon")
    if name == "lstm":
        return LSTMBaseline(**config)
    if name == "mlp":
        config.setdefault("history", protocol.hist_steps + 1)
        return MLPBaseline(**config)
    if name == "constant_velocity":
        config.setdefault("dt", protocol.dt)
        return ConstantVelocity(**config)
    raise ValueError(f"unknown model {name!r}; one of {sorted(MODEL_ARGUMENTS)}")
