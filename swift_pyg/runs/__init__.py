"""The run ledger: runs trained under shared caps into folders, resumed where interrupted, skipped where finished,
told apart by their settings (:mod:`.ledger`), and those caps (:mod:`.caps`). The experiments
(:mod:`swift_pyg.experiments`) stand on it. The ledger loads training (Lightning) on first use."""

from importlib import import_module

from .caps import CAPS, QUICK_BATCH_SIZE, QUICK_BATCHES, QUICK_CAPS, QUICK_SIM, QUICK_SWIFT, add_cap_arguments, caps

_LAZY = dict.fromkeys(
    (
        "NOT_THE_RUN",
        "config_changes",
        "fit_run",
        "is_finished",
        "learning_curve",
        "mean_spread",
        "run_model",
        "run_settings",
        "stopped_by",
    ),  # fmt: skip
    "ledger",
)

__all__ = [
    "CAPS",
    "QUICK_BATCHES",
    "QUICK_BATCH_SIZE",
    "QUICK_CAPS",
    "QUICK_SIM",
    "QUICK_SWIFT",
    "add_cap_arguments",
    "caps",
    *_LAZY,
]


def __getattr__(name):
    if name in _LAZY:
        return getattr(import_module(f".{_LAZY[name]}", __name__), name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
