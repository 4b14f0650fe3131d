"""Macroscopic views of a simulation: the space-time diagram of mean speed."""

from __future__ import annotations

import numpy as np

from .simulator import RECORD_HZ


def space_time_speed(columns: dict, cell_m: float = 50.0, cell_s: float = 10.0, lanes=None):
    """Mean speed (m/s) in cells of ``cell_m`` metres x ``cell_s`` seconds of recorded trajectories.

    ``lanes`` restricts to those Lane_IDs (e.g. the through lanes). Returns ``(speed [time, space],
    count [time, space])``; cells with no vehicle-step hold NaN.
    """
    keep = np.ones(len(columns["Frame_ID"]), bool) if lanes is None else np.isin(columns["Lane_ID"], lanes)
    t = (columns["Frame_ID"][keep] / RECORD_HZ // cell_s).astype(np.int64)
    x = (columns["Local_Y"][keep] // cell_m).astype(np.int64)
    shape = (int(t.max()) + 1, int(x.max()) + 1) if len(t) else (0, 0)
    total, count = np.zeros(shape), np.zeros(shape)
    np.add.at(total, (t, x), columns["v_Vel"][keep])
    np.add.at(count, (t, x), 1)
    with np.errstate(invalid="ignore"):
        return total / np.where(count > 0, count, np.nan), count
