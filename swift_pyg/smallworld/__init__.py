"""Small-world interaction graphs: information cost, batched simulated annealing (E_op), oracles, metrics."""
from .anneal import AnnealSchedule, anneal, to_edge_index
from .cost import information_cost
from .distance import characteristic_length, euclidean_t0, mean_history, scene_distances
from .graph import SmallWorldGraph, small_world_edges
from .reference import agent_cost, anneal_reference, exhaustive_optimum

__all__ = ["AnnealSchedule", "SmallWorldGraph", "agent_cost", "anneal", "anneal_reference", "characteristic_length",
           "euclidean_t0", "exhaustive_optimum", "information_cost", "mean_history", "scene_distances",
           "small_world_edges", "to_edge_index"]
