"""The paper's experiments as commands (``swift-pyg experiment NAME``): each table of the paper's Experiments
section as cells trained under one set of caps, resumable across sittings, with the published numbers beside
the measured ones. The tables (:mod:`.tables`) need nothing heavy; the runner loads training on first use."""

from importlib import import_module

from .tables import EXPERIMENTS, Cell, Experiment, Published

_LAZY = {"Plan": "runner", "run_cell": "runner", "run_experiment": "runner", "describe": "runner"}

__all__ = ["EXPERIMENTS", "Cell", "Experiment", "Published", "run", *_LAZY]


def run(name: str, plan, cells: list[int] | None = None, log=print, **grid) -> dict:
    """Run the experiment ``name`` (:func:`~.runner.run_experiment`; ``flowadapt`` runs its alpha / beta / gamma
    grid first, :func:`~.flowadapt.run_flowadapt` with the options ``grid``, then its cells)."""
    if name == "flowadapt":
        from .flowadapt import run_flowadapt

        return run_flowadapt(plan, cells, log=log, **grid)
    from .runner import run_experiment

    return run_experiment(name, plan, cells, log)


def __getattr__(name):
    if name in _LAZY:
        return getattr(import_module(f".{_LAZY[name]}", __name__), name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
