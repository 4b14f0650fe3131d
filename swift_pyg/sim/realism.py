r"""How much simulated traffic looks like real traffic: distributions of the same quantities, compared.

:func:`trajectory_quantities` takes trajectories in NGSIM's columns (SI; the simulator's output or a raw
NGSIM file read by :func:`swift_pyg.data.ngsim_io.read_ngsim_columns`) and gives, per row: the speed, the
acceleration and the jerk, all from the longitudinal position, smoothed the same way on every side (a centred
moving average over ``smooth_s`` seconds before each difference, so that measurement noise cannot make
real data look rougher, or a simulator smoother, than the driving is); the spacing (``Space_Headway``), the
time headway (spacing over speed) and the local density :math:`1000 / s` (veh/km/lane); the regime of the
row's spacing (Definitions 2-4 with the OVM ``regime_model``, as the datasets label scenes); and the lane
changes (:func:`~.calibration.lane_change_rate`'s rule). :func:`realism` compares two sets of them: the
two-sample Kolmogorov-Smirnov distance per quantity and regime, the speed-density (fundamental) diagram
as binned mean speeds and their RMS difference, and the lane-change rates.
"""

from __future__ import annotations

import numpy as np

from ..flow.ovm import OptimalVelocityModel
from ..flow.statistics import REGIMES, regime_of_spacing
from .calibration import kept_lane_changes, moving_average
from .simulator import RECORD_HZ

QUANTITIES = ("speed", "spacing", "time_headway", "acceleration", "jerk")
DENSITY_BINS = np.arange(0.0, 160.0, 10.0)  # veh/km/lane, the fundamental diagram's bins
MIN_BIN_ROWS = 50  # rows a density bin needs on both sides to enter the diagram's distance


def trajectory_quantities(
    columns: dict, hz: float = RECORD_HZ, smooth_s: float = 1.0, regime_model: str = "highway", persist_s: float = 1.0
) -> dict[str, np.ndarray]:
    """Per-row quantities of trajectories (see the module docstring); NaN where a row has none (no leader,
    a track's last frames)."""
    order = np.lexsort((columns["Frame_ID"], columns["Vehicle_ID"]))
    vehicle = np.asarray(columns["Vehicle_ID"])[order]
    frame = np.asarray(columns["Frame_ID"])[order]
    lane = np.asarray(columns["Lane_ID"])[order]
    y = np.asarray(columns["Local_Y"], float)[order]
    spacing = np.asarray(columns["Space_Headway"], float)[order]
    n = len(order)
    cont = np.zeros(n, bool)
    cont[:-1] = (vehicle[1:] == vehicle[:-1]) & (frame[1:] == frame[:-1] + 1)
    segment = np.cumsum(np.concatenate(([True], ~cont[:-1])))
    half = int(round(smooth_s * hz / 2))

    def derivative(x):  # forward difference of the smoothed signal within a run; NaN at its last row
        s = moving_average(x, segment, half)
        nxt = np.minimum(np.arange(n) + 1, n - 1)
        return np.where(cont, (s[nxt] - s) * hz, np.nan)

    speed = derivative(y)
    acceleration = derivative(speed)
    spacing = np.where(spacing > 0, spacing, np.nan)
    regime = np.where(np.isnan(spacing), -1, regime_of_spacing(np.nan_to_num(spacing, nan=1e3),
                                                               OptimalVelocityModel.named(regime_model)))  # fmt: skip
    step = np.zeros(n)
    step[1:] = np.where(vehicle[1:] == vehicle[:-1], np.abs(np.diff(y)), 0.0)
    with np.errstate(divide="ignore", invalid="ignore"):
        return {
            "speed": speed,
            "spacing": spacing,
            "time_headway": np.where(speed > 1.0, spacing / speed, np.nan),
            "acceleration": acceleration,
            "jerk": derivative(acceleration),
            "density": 1000.0 / spacing,
            "regime": regime,
            "lane_change": kept_lane_changes(vehicle, lane, int(round(persist_s * hz))),
            "distance": step,
        }


def concat_quantities(parts: list[dict]) -> dict[str, np.ndarray]:
    """The quantities of several recordings as one."""
    return {k: np.concatenate([p[k] for p in parts]) for k in parts[0]}


def ks_distance(a: np.ndarray, b: np.ndarray) -> float:
    """Two-sample Kolmogorov-Smirnov statistic, :math:`\\sup_x |F_a(x) - F_b(x)|`, of the finite values."""
    a, b = np.sort(a[np.isfinite(a)]), np.sort(b[np.isfinite(b)])
    if not len(a) or not len(b):
        return float("nan")
    x = np.concatenate((a, b))
    return float(
        np.abs(np.searchsorted(a, x, side="right") / len(a) - np.searchsorted(b, x, side="right") / len(b)).max()
    )


def fundamental_diagram(q: dict) -> tuple[np.ndarray, np.ndarray]:
    """Mean speed (m/s) and rows per :data:`DENSITY_BINS` bin of local density."""
    ok = np.isfinite(q["density"]) & np.isfinite(q["speed"])
    index = np.digitize(q["density"][ok], DENSITY_BINS) - 1
    inside = (index >= 0) & (index < len(DENSITY_BINS) - 1)
    bins = len(DENSITY_BINS) - 1
    count = np.bincount(index[inside], minlength=bins)
    total = np.bincount(index[inside], weights=q["speed"][ok][inside], minlength=bins)
    with np.errstate(invalid="ignore"):
        return total / np.where(count > 0, count, np.nan), count


def lane_change_rates(q: dict) -> dict[str, float]:
    """Lane changes per vehicle-km, overall and per regime (a change counts in the regime of its row)."""
    out = {}
    for name, sel in (
        ("overall", np.ones(len(q["regime"]), bool)),
        *((r, q["regime"] == i) for i, r in enumerate(REGIMES)),
    ):
        km = q["distance"][sel].sum() / 1000.0
        out[name] = float(q["lane_change"][sel].sum() / km) if km > 0 else float("nan")
    return out


def realism(real: dict, simulated: dict) -> dict:
    """Distances between two sets of :func:`trajectory_quantities`: ``ks[group][quantity]`` (groups
    ``overall`` and the regimes), ``fundamental_diagram`` (the RMS difference of the binned mean speeds, m/s,
    over bins with :data:`MIN_BIN_ROWS` rows on both sides, and the curves), ``lane_changes`` (both rates
    and the relative difference per group) and the rows of each side per group."""
    groups = {"overall": (np.ones(len(real["regime"]), bool), np.ones(len(simulated["regime"]), bool))}
    groups.update({r: (real["regime"] == i, simulated["regime"] == i) for i, r in enumerate(REGIMES)})
    ks = {g: {k: ks_distance(real[k][a], simulated[k][b]) for k in QUANTITIES} for g, (a, b) in groups.items()}
    (v_real, n_real), (v_sim, n_sim) = fundamental_diagram(real), fundamental_diagram(simulated)
    both = (n_real >= MIN_BIN_ROWS) & (n_sim >= MIN_BIN_ROWS)
    fd = float(np.sqrt(np.mean((v_real[both] - v_sim[both]) ** 2))) if both.any() else float("nan")
    rates_real, rates_sim = lane_change_rates(real), lane_change_rates(simulated)
    return {
        "ks": ks,
        "fundamental_diagram": {
            "rms_speed_difference": fd,
            "bins_compared": int(both.sum()),
            "density_bins": DENSITY_BINS.tolist(),
            "real_speed": v_real.tolist(),
            "simulated_speed": v_sim.tolist(),
        },
        "lane_changes": {
            g: {
                "real": rates_real[g],
                "simulated": rates_sim[g],
                "relative_difference": abs(rates_sim[g] - rates_real[g]) / rates_real[g]
                if rates_real[g]
                else float("nan"),
            }
            for g in rates_real
        },  # fmt: skip
        "rows": {g: {"real": int(a.sum()), "simulated": int(b.sum())} for g, (a, b) in groups.items()},
    }
