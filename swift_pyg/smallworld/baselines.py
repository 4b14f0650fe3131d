"""Deprecated: the baseline graphs moved to :mod:`swift_pyg.edges` (this alias goes in the next release)."""

from .._deprecated import moved

__getattr__ = moved(
    __name__, {name: f"swift_pyg.edges:{name}" for name in ("radius_edges", "knn_edges", "complete_edges")}
)
