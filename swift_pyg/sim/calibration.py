r"""DriverCalibration of the simulator's drivers to real trajectories: per-vehicle car-following fits, then drivers
drawn from the fitted vehicles.

1. :func:`following_observations`: from trajectories in NGSIM's columns (SI units, the simulator's
   :attr:`~.simulator.SimResult.columns` or a raw NGSIM file read by
   :func:`swift_pyg.data.ngsim_io.read_ngsim_columns`), one observation per row with a leader: the gap to the
   leader's rear, the speed, the leader's speed where the leader is known, and the acceleration over the next
   frame, :math:`(v_{k+1} - v_k) / \Delta t` (what the simulator's step applied). The leader is the
   ``Preceding`` vehicle, or, where a file does not name it (the US-101 extract), the vehicle of the file
   ahead in the same lane at the recorded ``Space_Headway``. Rows that cannot serve are counted by reason.
2. :func:`fit_car_following`: per vehicle, robust least squares of the model's acceleration
   (:mod:`.car_following`, IDM or OVM) on the observations, all vehicles at once (a batched
   Levenberg-Marquardt in log-parameters within :data:`BOUNDS`), with a weak prior towards the uncalibrated
   drivers so that a parameter the data cannot identify (the desired speed of a driver who never drove
   freely) stays near it instead of drifting.
3. :func:`acceleration_residuals` and :func:`~.noise.fit_acceleration_noise`: the driver noise that the fit
   leaves, as an Ornstein-Uhlenbeck acceleration term (:mod:`.noise`).
4. :class:`DriverCalibration`: the fitted vehicles' parameters (their joint distribution), the driver noise, the
   lane-change rate and MOBIL threshold, and the source; :class:`CalibratedDrivers` draws drivers from it.
"""

from __future__ import annotations

import dataclasses
import json
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import torch

from .car_following import MAX_DECELERATION, MODELS, PARAMETERS
from .human import HumanDriving
from .simulator import RECORD_HZ, Drivers

#: Bounds of every car-following parameter in a fit (SI units).
BOUNDS = {
    "v0": (5.0, 50.0),
    "T": (0.3, 4.0),
    "a": (0.2, 5.0),
    "b": (0.5, 5.0),
    "s0": (0.3, 10.0),
    "kappa": (0.05, 4.0),
    "s_c": (1.0, 100.0),
    "width": (1.0, 80.0),
}
LEADER_LENGTH = 4.5  # m, the leader's length where the file does not give it (NGSIM US-101's mean car)
#: The prior's width per parameter (log units) in a fit: weak, but for the comfortable deceleration b, which only
#: rows of approaching a slower leader tell and which a weak prior lets pile up at its bound.
PRIOR_SCALE = {**{name: 1.0 for name in BOUNDS}, "b": 0.3}


def prior(drivers: Drivers = Drivers()) -> dict[str, float]:
    """The central parameters of the uncalibrated drivers: the fits' prior and starting point."""
    mid = {k: float(np.mean(v)) for k, v in dataclasses.asdict(drivers).items() if isinstance(v, (int, float, tuple))}
    return {"v0": mid["v0"], "T": mid["time_gap"], "a": mid["max_accel"], "b": mid["comfortable_decel"],
            "s0": mid["min_gap"], "kappa": mid["kappa"], "s_c": mid["ovm_s_c"], "width": mid["ovm_width"]}  # fmt: skip


@dataclass
class FollowingObservations:
    """Car-following observations, one per usable row: ``vehicle`` ids, ``frame`` numbers and, in SI units,
    ``speed``, ``gap`` (to the leader's rear), ``leader_speed`` (NaN where the leader is not known),
    ``acceleration``, the ``leader``'s id (-1 where not known) and its length ``leader_length``; ``report``: the
    rows left out, by reason. ``gap`` and ``leader_speed`` may be ``[rows, J]``, the J vehicles ahead
    (:func:`~.human_calibration.leader_chain`)."""

    vehicle: np.ndarray
    frame: np.ndarray
    speed: np.ndarray
    gap: np.ndarray
    leader_speed: np.ndarray
    acceleration: np.ndarray
    leader: np.ndarray
    leader_length: np.ndarray
    report: dict

    def known(self) -> np.ndarray:
        """The rows whose leaders' speeds are all known (every one of J, in a leader chain)."""
        return np.isfinite(self.leader_speed).reshape(len(self), -1).all(1)

    def __len__(self) -> int:
        return len(self.vehicle)

    def select(self, mask: np.ndarray) -> FollowingObservations:
        return FollowingObservations(**{k: getattr(self, k)[mask] for k in OBSERVED}, report=dict(self.report))


#: The per-row fields of :class:`FollowingObservations`.
OBSERVED = ("vehicle", "frame", "speed", "gap", "leader_speed", "acceleration", "leader", "leader_length")


def _row_lookup(keys: np.ndarray, wanted: np.ndarray) -> np.ndarray:
    """Index of each ``wanted`` key in ``keys`` (unique), -1 where absent."""
    order = np.argsort(keys, kind="stable")
    i = np.minimum(np.searchsorted(keys[order], wanted), len(keys) - 1)
    return np.where(keys[order][i] == wanted, order[i], -1)


def moving_average(values: np.ndarray, segment: np.ndarray, half_window: int) -> np.ndarray:
    """Centred moving average of ``values`` over ``2 half_window + 1`` rows, within runs of equal ``segment``
    (rows in order; near a run's ends the window shrinks on both sides, so that a linear signal stays exact);
    NaN values are left out of it, and stay NaN."""
    if half_window <= 0:
        return values
    n = len(values)
    starts = np.concatenate(([0], np.flatnonzero(segment[1:] != segment[:-1]) + 1))
    ends = np.concatenate((starts[1:], [n])) - 1
    run = np.searchsorted(starts, np.arange(n), side="right") - 1
    k = np.arange(n)
    radius = np.minimum(np.minimum(k - starts[run], ends[run] - k), half_window)
    lo, hi = k - radius, k + radius
    finite = np.isfinite(values)
    cs = np.concatenate(([0.0], np.cumsum(np.where(finite, values, 0.0))))
    count = np.concatenate(([0], np.cumsum(finite)))
    return np.where(finite, (cs[hi + 1] - cs[lo]) / np.maximum(count[hi + 1] - count[lo], 1), np.nan)


def smoothing_window(smooth_s: float, hz: float = RECORD_HZ) -> int:
    """Frames of the centred moving average over ``smooth_s`` seconds (odd; 1: no smoothing)."""
    return 2 * int(round(smooth_s * hz / 2)) + 1


def following_observations(
    columns: dict,
    hz: float = RECORD_HZ,
    smooth_s: float = 0.0,
    leader_length: float = LEADER_LENGTH,
    match_tolerance: float = 1.0,
) -> FollowingObservations:
    """Car-following observations of trajectories in NGSIM's columns (SI; see the module docstring).

    ``columns`` needs ``Vehicle_ID, Frame_ID, Local_Y, v_Vel, Lane_ID, Space_Headway`` and takes
    ``Preceding`` and ``v_Length`` where present (0: unknown). Speeds are averaged over ``smooth_s`` seconds
    (centred, within each vehicle's run of consecutive frames) before the acceleration is taken from them: a
    measured speed's noise would otherwise dominate its 10 Hz differences; ``0`` keeps the speeds as they are
    (the simulator's own output). A leader found in the file counts where its distance ahead matches
    ``Space_Headway`` within ``match_tolerance`` metres.
    """
    required = ("Vehicle_ID", "Frame_ID", "Local_Y", "v_Vel", "Lane_ID", "Space_Headway")
    missing = [c for c in required if c not in columns]
    if missing:
        raise KeyError(f"following_observations: missing column(s) {missing}")
    order = np.lexsort((columns["Frame_ID"], columns["Vehicle_ID"]))
    n = len(order)
    col = {k: np.asarray(columns.get(k, np.zeros(n)))[order] for k in (*required, "Preceding", "v_Length")}
    vehicle, frame, lane = (col[k].astype(np.int64) for k in ("Vehicle_ID", "Frame_ID", "Lane_ID"))
    y, spacing, length = (col[k].astype(float) for k in ("Local_Y", "Space_Headway", "v_Length"))
    preceding = col["Preceding"].astype(np.int64)
    has_next = np.zeros(n, bool)
    has_next[:-1] = (vehicle[1:] == vehicle[:-1]) & (frame[1:] == frame[:-1] + 1)
    segment = np.cumsum(np.concatenate(([True], ~has_next[:-1])))
    v = moving_average(col["v_Vel"].astype(float), segment, smoothing_window(smooth_s, hz) // 2)
    nxt = np.minimum(np.arange(n) + 1, n - 1)
    acc = np.where(has_next, (v[nxt] - v) * hz, np.nan)
    # the leader: the named Preceding vehicle, else the file's next vehicle ahead in the lane at that spacing
    frames = int(frame.max()) + 2 if n else 1
    named = np.where(preceding > 0, _row_lookup(vehicle * frames + frame, preceding * frames + frame), -1)
    ahead_order = np.lexsort((y, lane, frame))
    ahead = np.full(n, -1)
    same = (frame[ahead_order][1:] == frame[ahead_order][:-1]) & (lane[ahead_order][1:] == lane[ahead_order][:-1])
    ahead[ahead_order[:-1][same]] = ahead_order[1:][same]
    matched = (ahead >= 0) & (np.abs(y[np.maximum(ahead, 0)] - y - spacing) <= match_tolerance)
    leader = np.where(named >= 0, named, np.where(matched, ahead, -1))
    known = leader >= 0
    lead = np.maximum(leader, 0)
    leader_speed = np.where(known, v[lead], np.nan)
    lengths = np.where(known & (length[lead] > 0), length[lead], leader_length)
    gap = spacing - lengths
    reasons = {
        "speed not known (NaN)": ~np.isfinite(v) | ~np.isfinite(acc) & has_next,
        "no leader (Space_Headway 0)": spacing <= 0,
        "last frame of a track or before a missing frame": ~has_next,
        "lane change in the next frame": has_next & (lane[nxt] != lane),
        "at the braking limit (censored)": acc <= -MAX_DECELERATION + 1e-6,
        "gap not positive after the leader's length": gap <= 0,
    }
    keep = np.ones(n, bool)
    report = {}
    for reason, bad in reasons.items():
        report[reason] = int((bad & keep).sum())
        keep &= ~bad
    report["leader known"] = int((keep & known).sum())
    leader_id = np.where(known, vehicle[lead], -1)
    fields = (vehicle, frame, v, gap, leader_speed, acc, leader_id, lengths)
    return FollowingObservations(*(f[keep] for f in fields), report)


@dataclass
class CarFollowingFit:
    """Per-vehicle fits of one model: ``params [V, P]`` (columns :attr:`names`), each vehicle's id, rows
    and acceleration RMSE (m/s²); ``report`` counts the vehicles left out."""

    model: str
    vehicle: np.ndarray
    params: np.ndarray
    rows: np.ndarray
    rmse: np.ndarray
    report: dict

    @property
    def names(self) -> tuple[str, ...]:
        return PARAMETERS[self.model]

    def median(self) -> dict[str, float]:
        return {k: float(np.median(self.params[:, i])) for i, k in enumerate(self.names)}

    def summary(self) -> dict:
        q = (
            np.percentile(self.params, (10, 50, 90), axis=0)
            if len(self.params)
            else np.full((3, len(self.names)), np.nan)
        )
        return {
            "vehicles": len(self.vehicle),
            "rows": int(self.rows.sum()),
            "rmse_median": float(np.median(self.rmse)) if len(self.rmse) else float("nan"),
            "percentiles_10_50_90": {k: q[:, i].tolist() for i, k in enumerate(self.names)},
            "left_out": self.report,
        }


def _padded(obs: FollowingObservations, min_rows: int):
    """Vehicles with at least ``min_rows`` observations and their observations padded to ``[V, M]`` (``[V, M, J]``
    for the gaps and speeds of J leaders)."""
    ids, inverse, counts = np.unique(obs.vehicle, return_inverse=True, return_counts=True)
    order = np.argsort(inverse, kind="stable")
    start = np.concatenate(([0], np.cumsum(counts)[:-1]))
    slot = np.arange(len(obs)) - start[inverse[order]]
    keep = counts >= min_rows
    new_index = np.cumsum(keep) - 1
    rows = keep[inverse[order]]
    V, M = int(keep.sum()), int(counts[keep].max()) if keep.any() else 0
    out = {}
    for name in ("speed", "gap", "leader_speed", "acceleration"):
        values = getattr(obs, name)
        t = np.zeros((V, M, *values.shape[1:]))
        t[new_index[inverse[order]][rows], slot[rows]] = np.nan_to_num(values[order][rows])
        out[name] = torch.from_numpy(t)
    mask = torch.zeros(V, M, dtype=torch.bool)
    mask[new_index[inverse[order]][rows], slot[rows]] = True
    return ids[keep], counts[keep], int((~keep).sum()), out, mask


def fit_car_following(
    obs: FollowingObservations,
    model: str = "idm",
    prior_params: dict | None = None,
    prior_scale: float | dict | None = None,
    noise: float = 0.5,
    robust: float = 1.0,
    min_rows: int = 50,
    iterations: int = 100,
) -> CarFollowingFit:
    r"""Per-vehicle fits of ``model`` (``"idm"``: rows with a known leader speed; ``"ovm"``: all rows).

    Each vehicle's log-parameters minimise
    :math:`\sum_k \rho\big((\hat a_k - a_k) / \sigma\big) + \sum_p (\theta_p - \theta^0_p)^2 / \tau^2`, with
    :math:`\rho` the soft-L1 loss of scale ``robust`` (rows the model does not describe, such as a merge
    or a yield, weigh less), :math:`\sigma` = ``noise`` (m/s²), the prior :math:`\theta^0` =
    ``prior_params`` (default :func:`prior`) and :math:`\tau` = ``prior_scale`` (in log units: one for every
    parameter, or per parameter; default :data:`PRIOR_SCALE`).
    Vehicles with fewer than ``min_rows`` observations are left out and counted.
    """
    if model not in MODELS:
        raise ValueError(f"unknown car-following model {model!r}; one of {sorted(MODELS)}")
    if model == "idm":
        obs = obs.select(obs.known())
    ids, rows, short, t, mask = _padded(obs, min_rows)
    names = PARAMETERS[model]
    p0 = {**prior(), **(prior_params or {})}
    theta0 = torch.tensor([np.log(p0[k]) for k in names], dtype=torch.float64)
    if isinstance(prior_scale, (int, float)):
        widths = {k: float(prior_scale) for k in names}
    else:
        widths = {**PRIOR_SCALE, **(prior_scale or {})}
    tau = torch.tensor([widths[k] for k in names], dtype=torch.float64)
    low = torch.tensor([np.log(BOUNDS[k][0]) for k in names], dtype=torch.float64)
    high = torch.tensor([np.log(BOUNDS[k][1]) for k in names], dtype=torch.float64)
    fn, weight = MODELS[model], mask.double()

    def residuals(theta):  # [V, P] -> [V, M + P]
        p = {k: theta[:, i, None].exp() for i, k in enumerate(names)}
        r = (fn(t["speed"], t["gap"], t["leader_speed"], p) - t["acceleration"]) / noise * weight
        z = (r / robust) ** 2
        soft_l1 = r * torch.sqrt(2.0 / (torch.sqrt(1.0 + z) + 1.0))  # its square is the soft-L1 loss
        return torch.cat((soft_l1, (theta - theta0) / tau), 1)

    theta = theta0.repeat(len(ids), 1)
    damping = torch.full((len(ids), 1, 1), 1e-3, dtype=torch.float64)
    r = residuals(theta)
    cost = (r**2).sum(1)
    eye = torch.eye(len(names), dtype=torch.float64)
    settled = torch.zeros(len(ids), dtype=torch.bool)
    for _ in range(iterations if len(ids) else 0):
        J = torch.stack(
            [torch.func.jvp(residuals, (theta,), (eye[i].expand_as(theta),))[1] for i in range(len(names))], -1
        )
        A, g = J.transpose(1, 2) @ J, (J.transpose(1, 2) @ r[..., None])
        step = torch.linalg.solve(A + damping * (A.diagonal(dim1=1, dim2=2)[..., None] * eye + 1e-9 * eye), -g)[..., 0]
        trial = torch.minimum(torch.maximum(theta + step, low), high)
        r_trial = residuals(trial)
        cost_trial = (r_trial**2).sum(1)
        better = cost_trial < cost
        # a vehicle is settled once an accepted step gains almost nothing, or no step of any size would
        settled |= (better & (cost - cost_trial <= 1e-10 * cost)) | (damping[:, 0, 0] >= 1e9)
        theta = torch.where(better[:, None], trial, theta)
        r = torch.where(better[:, None], r_trial, r)
        cost = torch.where(better, cost_trial, cost)
        damping = torch.where(better[:, None, None], damping / 3.0, damping * 4.0).clamp(1e-9, 1e9)
        if settled.all():
            break
    params = theta.exp()
    with torch.no_grad():
        err = (fn(t["speed"], t["gap"], t["leader_speed"], {k: params[:, i, None] for i, k in enumerate(names)})
               - t["acceleration"]) * weight  # fmt: skip
        rmse = torch.sqrt((err**2).sum(1) / weight.sum(1).clamp(min=1))
    return CarFollowingFit(model, ids, params.numpy(), rows, rmse.numpy(), {f"fewer than {min_rows} rows": short})


def acceleration_residuals(obs: FollowingObservations, fit: CarFollowingFit) -> FollowingObservations:
    """The rows of ``obs`` that ``fit`` describes (its vehicles; for IDM the rows with a known leader speed), with
    ``acceleration`` replaced by the residual: observed minus fitted acceleration (braking capped as the
    simulator caps it)."""
    row = _row_lookup(fit.vehicle, obs.vehicle)
    keep = (row >= 0) & (obs.known() if fit.model == "idm" else True)
    obs = obs.select(keep)
    p = {k: fit.params[row[keep], i] for i, k in enumerate(fit.names)}
    fitted = np.maximum(MODELS[fit.model](obs.speed, obs.gap, np.nan_to_num(obs.leader_speed), p), -MAX_DECELERATION)
    return dataclasses.replace(obs, acceleration=obs.acceleration - fitted)


def kept_lane_changes(vehicle: np.ndarray, lane: np.ndarray, hold: int) -> np.ndarray:
    """Rows (sorted by vehicle, then frame) where a vehicle enters a new lane that it keeps for at least
    ``hold`` rows, so that a track wandering on a lane boundary does not count each crossing."""
    n = len(lane)
    same = vehicle[1:] == vehicle[:-1]
    run_start = np.concatenate(([0], np.flatnonzero((lane[1:] != lane[:-1]) | ~same) + 1))
    run_length = np.diff(np.concatenate((run_start, [n])))
    starts = run_start[1:][same[run_start[1:] - 1]]  # a new lane, the same vehicle
    change = np.zeros(n, bool)
    change[starts[run_length[np.searchsorted(run_start, starts)] >= hold]] = True
    return change


def lane_change_rate(columns: dict, hz: float = RECORD_HZ, persist_s: float = 1.0) -> dict:
    """Lane changes per vehicle-kilometre: changes of ``Lane_ID`` kept for ``persist_s`` seconds
    (:func:`kept_lane_changes`) over the distance driven along ``Local_Y``."""
    order = np.lexsort((columns["Frame_ID"], columns["Vehicle_ID"]))
    vehicle, lane = np.asarray(columns["Vehicle_ID"])[order], np.asarray(columns["Lane_ID"])[order]
    y = np.asarray(columns["Local_Y"], float)[order]
    changes = int(kept_lane_changes(vehicle, lane, int(round(persist_s * hz))).sum())
    km = float(np.abs(np.diff(y))[vehicle[1:] == vehicle[:-1]].sum()) / 1000.0
    return {"lane_changes": changes, "vehicle_km": km, "per_vehicle_km": changes / km if km > 0 else float("nan")}


@dataclass(frozen=True)
class CalibratedDrivers(Drivers):
    """:class:`~.simulator.Drivers` whose cars draw their car-following parameters from fitted vehicles
    (``samples``: one tuple of ``names`` values per fitted vehicle, drawn with replacement: their joint
    distribution); trucks, lengths and politeness stay those of :class:`Drivers`."""

    names: tuple = ()
    samples: tuple = ()

    def sample(self, rng: np.random.Generator, n: int) -> dict:
        out = super().sample(rng, n)
        if self.samples:
            drawn = np.asarray(self.samples)[rng.integers(len(self.samples), size=n)]
            car = out["cls"] != 3
            for i, name in enumerate(self.names):  # a driver's own (reaction time) where Drivers draws none
                out[name] = np.where(car, drawn[:, i], out.get(name, drawn[:, i]))
        return out


@dataclass(frozen=True)
class DriverCalibration:
    """What the simulator takes from real data (:func:`load_driver_calibration`, ``swift-pyg simulate --calibration``):
    the car-following ``model``, the fitted vehicles' parameters (``fits``: model -> ``{"names", "samples"}``),
    the MOBIL ``lane_change_threshold`` that matches the real lane-change rate (or one per regime, matching each
    regime's), ``source`` (files, counts,
    the command that made it), ``acceleration_noise`` (model -> the :func:`~.noise.fit_acceleration_noise`
    of that fit's residuals; a model without an entry drives without noise) and ``human`` (the
    :class:`~.human.HumanDriving` settings fitted, :mod:`.human_calibration`; empty: drivers are not human)."""

    model: str
    fits: dict
    lane_change_threshold: float | list
    source: dict
    acceleration_noise: dict = dataclasses.field(default_factory=dict)
    human: dict = dataclasses.field(default_factory=dict)

    def drivers(self, model: str | None = None) -> CalibratedDrivers:
        model = model or self.model
        if model not in self.fits:
            raise ValueError(
                f"this calibration fitted {sorted(self.fits)}, not {model!r} ({self.source.get('command')})"
            )
        fit = self.fits[model]
        return CalibratedDrivers(names=tuple(fit["names"]), samples=tuple(tuple(s) for s in fit["samples"]))

    def apply(self, config, model: str | None = None):
        """``config`` (a :class:`~.simulator.SimConfig`) with the calibrated drivers, model, threshold, noise and
        human driving."""
        model = model or self.model
        noise = self.acceleration_noise.get(model)
        return dataclasses.replace(
            config,
            car_following=model,
            drivers=self.drivers(model),
            lane_change_threshold=self.lane_change_threshold,
            acceleration_noise=(noise["sigma"], noise["tau"]) if noise else (),
            human=HumanDriving(**self.human) if self.human else None,
        )

    def save(self, path: str | Path):
        Path(path).write_text(json.dumps(dataclasses.asdict(self), indent=1))


#: The calibrations shipped with the package, fitted to the US-101 data by ``swift-pyg calibrate`` (their commands
#: are in their files): ``us101``, and ``us101_human`` with human drivers and a lane-change threshold per regime.
DRIVER_CALIBRATIONS = {name: Path(__file__).with_name(f"calibration_{name}.json") for name in ("us101", "us101_human")}
#: The drivers of the demo and of the shipped configuration sim (the experiments); the accuracy benchmark keeps
#: the uncalibrated.
DEFAULT_DRIVERS = "us101"


def load_driver_calibration(calibration: str | Path | DriverCalibration) -> DriverCalibration:
    """A :class:`DriverCalibration` by name (:data:`DRIVER_CALIBRATIONS`) or from a JSON file; errors name the file."""
    if isinstance(calibration, DriverCalibration):
        return calibration
    path = Path(DRIVER_CALIBRATIONS.get(str(calibration), calibration))
    if not path.is_file():
        raise FileNotFoundError(
            f"calibration {calibration!r}: no such file, and not one of {sorted(DRIVER_CALIBRATIONS)}"
        )
    try:
        raw = json.loads(path.read_text())
        return DriverCalibration(**raw)
    except (json.JSONDecodeError, TypeError) as err:
        raise ValueError(f"{path}: not a calibration file ({err})") from None
