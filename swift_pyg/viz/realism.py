"""Simulated against real traffic: the distributions of :mod:`swift_pyg.sim.realism`, overlaid."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from ..sim.realism import DENSITY_BINS, QUANTITIES, fundamental_diagram
from .backend import subplots

UNITS = {"speed": "m/s", "spacing": "m", "time_headway": "s", "acceleration": "m/s²", "jerk": "m/s³"}
RANGES = {"speed": (0, 40), "spacing": (0, 120), "time_headway": (0, 8), "acceleration": (-4, 4), "jerk": (-4, 4)}


def plot_realism(sets: dict[str, dict], path: str | Path, title: str = ""):
    """One PNG: a histogram per quantity and the speed-density diagram, one line per set of
    :func:`~swift_pyg.sim.realism.trajectory_quantities` (``sets``: label -> quantities; the first is the real)."""
    fig, axes = subplots(2, 3, figsize=(13, 7))
    for ax, name in zip(axes.flat, QUANTITIES):
        bins = np.linspace(*RANGES[name], 61)
        for label, q in sets.items():
            values = q[name][np.isfinite(q[name])]
            ax.hist(values, bins=bins, density=True, histtype="step", linewidth=1.5, label=label)
        ax.set(xlabel=f"{name.replace('_', ' ')} ({UNITS[name]})", ylabel="density")
    ax = axes.flat[-1]
    centres = (DENSITY_BINS[1:] + DENSITY_BINS[:-1]) / 2
    for label, q in sets.items():
        speed, count = fundamental_diagram(q)
        ax.plot(centres, np.where(count >= 50, speed, np.nan), marker="o", label=label)
    ax.set(xlabel="local density 1000 / spacing (veh/km/lane)", ylabel="mean speed (m/s)", title="speed-density")
    axes.flat[0].legend()
    fig.suptitle(title)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
