"""The figures of the graph and regime reports."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from ..flow.statistics import REGIMES, STAT_NAMES
from .backend import subplots

REGIME_COLOURS = {"free": "tab:green", "synchronized": "tab:orange", "congested": "tab:red"}


def plot_graph_metrics(metrics: dict, path: str | Path, title: str = "") -> None:
    """Histograms of clustering, path length and sigma over the scenes, one line per graph (``metrics``: graph
    name -> per-scene rows of :func:`swift_pyg.smallworld.metrics.graph_metrics`)."""
    keys = ("clustering", "path_length", "sigma")
    fig, axes = subplots(1, len(keys), figsize=(12, 3.6))
    for ax, key in zip(axes, keys, strict=True):
        for name, rows in metrics.items():
            values = np.array([r[key] for r in rows], dtype=float)
            values = values[np.isfinite(values)]
            if len(values):
                ax.hist(values, bins=30, histtype="step", label=f"{name} ({len(values)})")
        ax.set(xlabel=key.replace("_", " "), ylabel="scenes")
    axes[0].legend(fontsize=7)
    fig.suptitle(title or "interaction graphs")
    fig.tight_layout()
    fig.savefig(path, dpi=110)


def plot_regimes(stats: np.ndarray, regimes: np.ndarray, path: str | Path, title: str = "") -> None:
    """Speed-density scatter of the scenes (``stats [S, F]`` of :data:`~swift_pyg.flow.STAT_NAMES`), coloured
    by regime."""
    density, speed = stats[:, STAT_NAMES.index("density")], stats[:, STAT_NAMES.index("mean_speed")]
    fig, ax = subplots(figsize=(6, 4))
    for i, name in enumerate(REGIMES):
        sel = regimes == i
        ax.scatter(density[sel], speed[sel], s=4, alpha=0.4, c=REGIME_COLOURS[name], label=f"{name} ({sel.sum()})")
    ax.set(xlabel="density (veh/km/lane)", ylabel="mean speed (m/s)", title=title or "flow regimes")
    ax.legend(markerscale=3)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
