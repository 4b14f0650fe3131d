"""Plots (matplotlib, written as PNG)."""
from .space_time import plot_space_time

__all__ = ["plot_space_time"]
