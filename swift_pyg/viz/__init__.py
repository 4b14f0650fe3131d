"""Plots (matplotlib, written as PNG)."""

from .prediction import draw_prediction, plot_prediction, plot_predictions
from .realism import plot_realism
from .reports import plot_graph_metrics, plot_regimes
from .space_time import plot_space_time

__all__ = [
    "draw_prediction",
    "plot_graph_metrics",
    "plot_prediction",
    "plot_predictions",
    "plot_realism",
    "plot_regimes",
    "plot_space_time",
]
