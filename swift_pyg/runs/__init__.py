"""The run ledger: runs trained under shared caps into folders, resumed where interrupted, skipped where finished
(:mod:`.ledger`, which loads training on first use), what a run folder says without training (:mod:`.folders`:
its curve, why it stopped), and the caps (:mod:`.caps`). The settings that make a run are
:mod:`swift_pyg.config.settings`'. The experiments (:mod:`swift_pyg.experiments`) stand on it."""

from importlib import import_module

from .caps import CAPS, QUICK_BATCH_SIZE, QUICK_BATCHES, QUICK_CAPS, QUICK_SIM, QUICK_SWIFT, add_cap_arguments, caps
from .folders import learning_curve, mean_spread, stopped_by

_LAZY = dict.fromkeys(("fit_run", "has_weights", "is_finished", "run_model"), "ledger")

__all__ = [
    "CAPS",
    "QUICK_BATCHES",
    "QUICK_BATCH_SIZE",
    "QUICK_CAPS",
    "QUICK_SIM",
    "QUICK_SWIFT",
    "add_cap_arguments",
    "caps",
    "learning_curve",
    "mean_spread",
    "stopped_by",
    *_LAZY,
]


def __getattr__(name):
    if name in _LAZY:
        return getattr(import_module(f".{_LAZY[name]}", __name__), name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
