"""Small-world interaction graphs: the graph spec, information cost, batched simulated annealing (E_op),
oracles, metrics and the graph report's tables."""

from .anneal import AnnealSchedule, anneal
from .cost import information_cost
from .distance import characteristic_length, euclidean_t0, mean_history, scene_distances
from .graph import SmallWorldGraph, small_world_edges
from .reference import agent_cost, anneal_reference, exhaustive_optimum
from .spec import NEUTRAL_REGIME_TABLE, PAPER_REGIME_TABLE, SmallWorldSpec, read_regime_table, write_regime_table

__all__ = [
    "NEUTRAL_REGIME_TABLE",
    "PAPER_REGIME_TABLE",
    "AnnealSchedule",
    "SmallWorldGraph",
    "SmallWorldSpec",
    "agent_cost",
    "anneal",
    "anneal_reference",
    "characteristic_length",
    "euclidean_t0",
    "exhaustive_optimum",
    "information_cost",
    "mean_history",
    "read_regime_table",
    "scene_distances",
    "small_world_edges",
    "write_regime_table",
]
