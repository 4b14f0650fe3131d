"""Layers a user imports: flow regime encoder (interaction convolutions, graph learner, ... follow)."""
from .flow_regime import FlowRegimeEncoder

__all__ = ["FlowRegimeEncoder"]
