"""The paper's experiments as commands (``swift-pyg experiment NAME``): each table of the paper's Experiments
section as cells trained under one set of caps, resumable across sittings, with the published numbers beside
the measured ones. The tables (:mod:`.tables`) need nothing heavy; the runner loads training on first use."""

from importlib import import_module

from .tables import EXPERIMENTS, Cell, Experiment, Published

_LAZY = {"Plan": "runner", "run_cell": "runner", "run_experiment": "runner"}

__all__ = ["EXPERIMENTS", "Cell", "Experiment", "Published", *_LAZY]


def __getattr__(name):
    if name in _LAZY:
        return getattr(import_module(f".{_LAZY[name]}", __name__), name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
