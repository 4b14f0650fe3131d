"""Space-time diagram of a simulation run."""

from __future__ import annotations

from pathlib import Path

from ..sim import space_time_speed
from .backend import subplots


def plot_space_time(columns: dict, path: str | Path, title: str = "", cell_m: float = 50.0, cell_s: float = 10.0):
    """Write a PNG of mean speed over position (x) and time (y); stop-and-go waves show as dark stripes."""
    speed, _ = space_time_speed(columns, cell_m, cell_s)
    fig, ax = subplots(figsize=(7, 4.5))
    image = ax.imshow(
        speed,
        origin="lower",
        aspect="auto",
        cmap="RdYlGn",
        vmin=0,
        extent=(0, speed.shape[1] * cell_m, 0, speed.shape[0] * cell_s),
    )
    ax.set(xlabel="position along the road (m)", ylabel="time (s)", title=title or "mean speed")
    fig.colorbar(image, ax=ax, label="m/s")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
