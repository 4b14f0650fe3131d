"""Training and evaluation.

:func:`evaluate` needs only PyTorch; the Lightning parts (:func:`train`, :class:`TrajectoryModule`,
:class:`TrajectoryDataModule`, the torchmetrics metrics) load on first use, so ``swift_pyg.nn`` and
``swift_pyg.models`` never need Lightning.
"""

from importlib import import_module

from .evaluate import evaluate

_LAZY = {
    "train": "fit",
    "load_model": "fit",
    "build_trainer": "fit",
    "TrajectoryModule": "module",
    "TrajectoryDataModule": "data",
    "HorizonRMSE": "metrics",
    "MinADE": "metrics",
    "MinFDE": "metrics",
    "load_config": "config",
    "ConfigError": "config",
    "dataset_from_config": "datasets",
    "evaluation_table": "workflows",
    "predict_scene": "workflows",
    "plot_scene": "workflows",
}

__all__ = ["evaluate", *_LAZY]


def __getattr__(name):
    if name in _LAZY:
        return getattr(import_module(f".{_LAZY[name]}", __name__), name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
