"""Predictions as PNGs: one scene (history, ground truth, the K modes, the interaction graph), or a grid of
such panels (models side by side, one scene per row)."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from .backend import subplots

#: Scenes wider than this many times their height are drawn with the y axis stretched instead of to scale.
MAX_ASPECT = 6.0


def draw_prediction(
    ax,
    history: np.ndarray,
    history_mask: np.ndarray,
    trajectory: np.ndarray,
    prob: np.ndarray,
    target: np.ndarray,
    future: np.ndarray | None = None,
    future_mask: np.ndarray | None = None,
    edge_index: np.ndarray | None = None,
    lanes: np.ndarray | None = None,
    lane_mask: np.ndarray | None = None,
    title: str = "",
) -> None:
    """Draw one scene on the matplotlib axes ``ax`` (all arrays of that scene, in one frame).

    ``history [N, H, 2]`` with ``history_mask [N, H]``; ``trajectory [N, K, T, 2]`` and ``prob [N, K]``
    (the modes of the ``target [N]`` agents are drawn, their line width by probability); ``future [N, T, 2]``
    the ground truth; ``edge_index [2, E]`` drawn between positions at t0 (source -> target);
    ``lanes [L, P, 2]`` centerlines.
    """
    if lanes is not None:
        for lane, mask in zip(lanes, lane_mask if lane_mask is not None else np.ones(lanes.shape[:2], bool)):
            ax.plot(lane[mask, 0], lane[mask, 1], color="0.85", lw=6, solid_capstyle="round", zorder=0)
    pos = history[:, -1]
    if edge_index is not None and edge_index.size:
        for j, i in edge_index.T:
            if i != j:
                ax.annotate(
                    "",
                    xy=pos[i],
                    xytext=pos[j],
                    zorder=1,
                    arrowprops=dict(arrowstyle="->", color="tab:purple", alpha=0.35, lw=0.8),
                )
    for n in range(history.shape[0]):
        h = history[n][history_mask[n]]
        ax.plot(h[:, 0], h[:, 1], color="tab:blue" if target[n] else "0.4", lw=1.5, zorder=2)
        if future is not None:
            f = future[n][future_mask[n]] if future_mask is not None else future[n]
            ax.plot(f[:, 0], f[:, 1], color="black", ls="--", lw=1.0, zorder=2)
    ax.scatter(pos[:, 0], pos[:, 1], s=30, c=np.where(target, "tab:blue", "0.4"), zorder=3)
    from matplotlib import colormaps

    colors = colormaps["autumn"](np.linspace(0, 0.8, trajectory.shape[1]))
    for n in np.flatnonzero(target):
        for k in np.argsort(-prob[n]):
            ax.plot(
                trajectory[n, k, :, 0],
                trajectory[n, k, :, 1],
                color=colors[k],
                zorder=4,
                lw=0.8 + 4 * float(prob[n, k]),
                label=f"mode {k}: p={prob[n, k]:.2f}" if n == target.argmax() else None,
            )
    ax.plot([], [], color="black", ls="--", label="ground truth")
    ax.plot([], [], color="tab:blue", label="history (target)")
    ax.plot([], [], color="tab:purple", alpha=0.5, label="interaction edge")
    shown = [history[history_mask], trajectory[target.astype(bool)].reshape(-1, 2)]
    if future is not None:
        shown.append(future[future_mask] if future_mask is not None else future.reshape(-1, 2))
    width, height = np.ptp(np.concatenate(shown), axis=0)
    stretched = width > MAX_ASPECT * max(height, 1.0)  # a highway: to scale, its lanes would be one line
    ax.set_aspect("auto" if stretched else "equal", adjustable="datalim")
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m, stretched)" if stretched else "y (m)")
    ax.set_title(title)
    ax.legend(loc="upper left", fontsize=7, ncol=2)


def plot_prediction(path: str | Path, *arrays, **options) -> None:
    """Write the plot of one scene: the arguments of :func:`draw_prediction` after ``ax``."""
    plot_predictions(path, [[{"arrays": arrays, **options}]], panel_size=(12, 4.5))


def plot_predictions(path: str | Path, panels: list[list[dict]], panel_size: tuple = (8, 3.6)) -> None:
    """Write a grid of scene panels: ``panels[row][column]`` holds ``arrays`` (the positional arguments of
    :func:`draw_prediction` after ``ax``) and its keyword arguments."""
    rows, cols = len(panels), max(len(r) for r in panels)
    fig, axes = subplots(rows, cols, figsize=(panel_size[0] * cols, panel_size[1] * rows), squeeze=False)
    for r, row in enumerate(panels):
        for c in range(cols):
            if c < len(row):
                panel = dict(row[c])
                draw_prediction(axes[r][c], *panel.pop("arrays"), **panel)
            else:
                axes[r][c].axis("off")
    fig.tight_layout()
    fig.savefig(path, dpi=120)
