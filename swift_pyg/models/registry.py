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
    """The keyword arguments of ``cls`` and their defaults (None where there is none)."""
    parameters = inspect.signature(cls.__init__).parameters.values()
    return {p.name: None if p.default is p.empty else p.default for p in parameters if p.name != "self"}


#: The classes of the models other than SWIFT, by name.
BASELINES = {"lstm": LSTMBaseline, "mlp": MLPBaseline, "constant_velocity": ConstantVelocity}

#: Every model's arguments a configuration may set: SWIFT's groups of fields, a baseline's arguments with their
#: defaults.
MODEL_ARGUMENTS = {
    "swift": {
        name: {f.name: None for f in dataclasses.fields(group) if (name, f.name) not in FROM_PROTOCOL}
        for name, group in SWIFT_GROUPS.items()
    },
    **{name: _init_arguments(cls) for name, cls in BASELINES.items()},
}
#: The models without parameters: nothing to train, no checkpoint to load.
WITHOUT_WEIGHTS = frozenset({"constant_velocity"})


def _horizon(arguments: dict, protocol: Protocol, key: str) -> None:
    """Set the model's horizon to the protocol's future steps; another given one is an error naming ``key``."""
    if arguments.setdefault("horizon", protocol.fut_steps) != protocol.fut_steps:
        raise ValueError(f"{key}={arguments['horizon']} but the protocol has {protocol.fut_steps} future steps")


def model_arguments(name: str, config: dict, protocol: Protocol) -> dict:
    """Every argument :func:`build_model` builds model ``name`` with: ``config``, what the protocol sets (the
    horizon; SWIFT's loss protocol and weights unless ``config`` sets them; the MLP's history, constant
    velocity's step) and every other default spelled out, so that two configurations that build the same model
    give the same arguments. For SWIFT a mapping of its :class:`SWIFTConfig` groups."""
    if name == "swift":
        unknown = sorted(set(config) - set(SWIFT_GROUPS))
        if unknown:
            raise ValueError(f"SWIFT's model.config has the groups {list(SWIFT_GROUPS)}, not {unknown}")
        groups = {group: dict(config.get(group) or {}) for group in SWIFT_GROUPS}
        _horizon(groups["architecture"], protocol, "model.config.architecture.horizon")
        loss = groups["loss"]
        loss.update(protocol=protocol.name, loss_weights=tuple(loss.get("loss_weights") or protocol.loss_weights))
        return dataclasses.asdict(SWIFTConfig.from_dict(groups))
    if name not in BASELINES:
        raise ValueError(f"unknown model {name!r}; one of {sorted(MODEL_ARGUMENTS)}")
    config = dict(config)
    _horizon(config, protocol, "model.config.horizon")
    if name == "mlp":
        config.setdefault("history", protocol.hist_steps + 1)
    if name == "constant_velocity":
        config.setdefault("dt", protocol.dt)
    return {**MODEL_ARGUMENTS[name], **config}


def build_model(name: str, config: dict, protocol: Protocol, graph: SmallWorldSpec | None = None) -> nn.Module:
    """The model ``name`` with ``config``, predicting the protocol's future (its steps of ``1 / hz`` s); SWIFT
    also takes the protocol's loss (and its loss weights unless ``config`` sets them) and the graph spec."""
    arguments = model_arguments(name, config, protocol)
    if name == "swift":
        return SWIFT(SWIFTConfig.from_dict(arguments), SmallWorldSpec() if graph is None else graph)
    return BASELINES[name](**arguments)
