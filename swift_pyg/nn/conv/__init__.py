"""Interaction graph convolutions (PyG ``MessagePassing`` layers)."""

from .adjacency import (
    co_influenced_adjacency,
    co_influencing_adjacency,
    dense_adjacencies,
    dense_normalize,
    direct_adjacency,
    normalize,
)
from .interaction_conv import CoInfluencedConv, CoInfluencingConv, DirectInteractionConv

__all__ = [
    "CoInfluencedConv",
    "CoInfluencingConv",
    "DirectInteractionConv",
    "co_influenced_adjacency",
    "co_influencing_adjacency",
    "dense_adjacencies",
    "dense_normalize",
    "direct_adjacency",
    "normalize",
]
