"""Plots (matplotlib, written as PNG)."""
from .prediction import plot_prediction
from .space_time import plot_space_time

__all__ = ["plot_prediction", "plot_space_time"]
