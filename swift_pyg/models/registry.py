"""The models a run can name (``model.name`` of a configuration) and how they are built."""

from __future__ import annotations

import dataclasses
import inspect

from torch import nn

from ..protocol import Protocol
from ..smallworld import SmallWorldSpec
from .baselines import ConstantVelocity, LSTMBaseline, MLPBaseline
from .swift import SWIFT, SWIFTConfig

#: SWIFTConfig fields a run sets from its protocol, not from ``model.config``.
FROM_PROTOCOL = ("protocol",)


def _init_arguments(cls) -> dict:
    return {name: None for name in inspect.signature(cls.__init__).parameters if name != "self"}


MODEL_ARGUMENTS = {
    "swift": {f.name: None for f in dataclasses.fields(SWIFTConfig) if f.name not in FROM_PROTOCOL},
    "lstm": _init_arguments(LSTMBaseline),
    "mlp": _init_arguments(MLPBaseline),
    "constant_velocity": _init_arguments(ConstantVelocity),
}
#: The models without parameters: nothing to train, no checkpoint to load.
WITHOUT_WEIGHTS = frozenset({"constant_velocity"})


def build_model(name: str, config: dict, protocol: Protocol, graph: SmallWorldSpec | None = None) -> nn.Module:
    """The model ``name`` with ``config``, predicting the protocol's future (its steps of ``1 / hz`` s); SWIFT
    also takes the protocol's loss (and its loss weights unless ``config`` sets them) and the graph spec."""
    config, horizon = dict(config), protocol.fut_steps
    if config.setdefault("horizon", horizon) != horizon:
        raise ValueError(f"model.config.horizon={config['horizon']} but the protocol has {horizon} future steps")
    if name == "swift":
        config["loss_weights"] = tuple(config.get("loss_weights") or protocol.loss_weights)
        return SWIFT(SWIFTConfig(**config, protocol=protocol.name), SmallWorldSpec() if graph is None else graph)
    if name == "lstm":
        return LSTMBaseline(**config)
    if name == "mlp":
        config.setdefault("history", protocol.hist_steps + 1)
        return MLPBaseline(**config)
    if name == "constant_velocity":
        config.setdefault("dt", protocol.dt)
        return ConstantVelocity(**config)
    raise ValueError(f"unknown model {name!r}; one of {sorted(MODEL_ARGUMENTS)}")
