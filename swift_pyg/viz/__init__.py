"""Plots (matplotlib, written as PNG)."""

from .prediction import plot_prediction
from .reports import plot_graph_metrics, plot_regimes
from .space_time import plot_space_time

__all__ = ["plot_graph_metrics", "plot_prediction", "plot_regimes", "plot_space_time"]
