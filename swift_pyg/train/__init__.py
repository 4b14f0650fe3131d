"""Training (Lightning: the module, the data module, fit, the torchmetrics metrics, the thread policy) and
:func:`evaluate`.

:func:`evaluate` needs only PyTorch; the Lightning parts load on first use, so ``swift_pyg.nn`` and
``swift_pyg.models`` never need Lightning. Checkpoints are :mod:`swift_pyg.checkpoint`'s, configurations
:mod:`swift_pyg.config`'s, the run ledger :mod:`swift_pyg.runs`'.
"""

from importlib import import_module

from .evaluate import evaluate

_LAZY = {
    "train": "fit",
    "build_trainer": "fit",
    "TrajectoryModule": "module",
    "TrajectoryDataModule": "data",
    "HorizonRMSE": "metrics",
    "MinADE": "metrics",
    "MinFDE": "metrics",
}

__all__ = ["evaluate", *_LAZY]


def __getattr__(name):
    if name in _LAZY:
        return getattr(import_module(f".{_LAZY[name]}", __name__), name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
