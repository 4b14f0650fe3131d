"""The models a run can name (``model.name`` of a configuration) and how they are built."""
from __future__ import annotations

import dataclasses
import inspect

from torch import nn

from ..models import SWIFT, ConstantVelocity, LSTMBaseline, SWIFTConfig


def _init_arguments(cls) -> dict:
    return {name: None for name in inspect.signature(cls.__init__).parameters if name != "self"}


MODEL_ARGUMENTS = {
    "swift": {f.name: None for f in dataclasses.fields(SWIFTConfig)},
    "lstm": _init_arguments(LSTMBaseline),
    "constant_velocity": _init_arguments(ConstantVelocity),
}


def build_model(name: str, config: dict, horizon: int, dt: float) -> nn.Module:
    """The model ``name`` with ``config``, predicting ``horizon`` steps of ``dt`` seconds (the data's)."""
    config = dict(config)
    if config.setdefault("horizon", horizon) != horizon:
        raise ValueError(f"model.config.horizon={config['horizon']} but the data has {horizon} future steps")
    if name == "swift":
        if isinstance(config.get("loss_weights"), list):
            config["loss_weights"] = tuple(config["loss_weights"])
        return SWIFT(SWIFTConfig(**config))
    if name == "lstm":
        return LSTMBaseline(**config)
    if name == "constant_velocity":
        config.setdefault("dt", dt)
        return ConstantVelocity(**config)
    raise ValueError(f"unknown model {name!r}; one of {sorted(MODEL_ARGUMENTS)}")
