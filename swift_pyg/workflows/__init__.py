"""The workflows behind the ``swift-pyg`` commands: configurations, datasets and checkpoints in; tables, JSON
and figures out. They raise (``ConfigError``, ``ValueError``, ``FileNotFoundError``) where the command line
prints an error; nothing here parses arguments or exits. Each loads on first use (training needs Lightning)."""

from importlib import import_module

_LAZY = {
    "simulate_to_ngsim": "simulate",
    "calibrate_drivers": "calibrate",
    "dataset_config": "datasets",
    "prepare": "datasets",
    "train_run": "training",
    "evaluation_table": "evaluation",
    "evaluate_checkpoint": "evaluation",
    "model_or_constant_velocity": "evaluation",
    "predict_scene": "prediction",
    "write_prediction": "prediction",
    "scene_of": "prediction",
    "plot_scene": "prediction",
    "plot_by_regime": "prediction",
    "plot_checkpoints": "prediction",
    "report": "reports",
    "write_graph_report": "reports",
    "write_regime_report": "reports",
    "run_demo": "demo",
    "predictability": "predictability",
}

__all__ = list(_LAZY)


def __getattr__(name):
    if name in _LAZY:
        return getattr(import_module(f".{_LAZY[name]}", __name__), name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
