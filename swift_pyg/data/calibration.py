"""Fitting the simulator's drivers to real trajectories (:mod:`swift_pyg.sim.calibration`) from the files on
disk: raw NGSIM ``.txt`` files and CommonRoad scenarios; ``swift-pyg calibrate`` runs :func:`calibrate`.

The NGSIM US-101 extract names no leader (``Preceding`` is 0) but keeps each vehicle's real
``Space_Headway``: a leader of the file is used where its distance ahead matches it, which gives its speed
(IDM needs it). The CommonRoad scenes hold every vehicle, so leaders are found from the positions: the
nearest vehicle ahead within half a lane of the follower's heading line.
"""

from __future__ import annotations

import dataclasses
import hashlib
from pathlib import Path

import numpy as np
from tqdm.auto import tqdm

from ..flow.statistics import REGIMES
from ..sim import RECORD_HZ, simulate
from ..sim.calibration import (
    LEADER_LENGTH,
    OBSERVED,
    DriverCalibration,
    FollowingObservations,
    acceleration_residuals,
    fit_car_following,
    following_observations,
    lane_change_rate,
    smoothing_window,
)
from ..sim.human_calibration import fit_anticipation, fit_drift, fit_estimation_errors, fit_reaction_time
from ..sim.noise import autocorrelation, fit_acceleration_noise
from ..sim.realism import concat_quantities, lane_change_rates, trajectory_quantities
from .commonroad_io import read_commonroad
from .ngsim_io import read_ngsim_columns
from .simulated import regime_scenarios
from .tracks import Tracks

LANE_WIDTH = 12 * 0.3048  # m, US-101's lanes
#: MOBIL thresholds (m/s²) simulated to find the one that gives the real lane-change rate.
THRESHOLDS = (0.05, 0.1, 0.2, 0.4, 0.8, 1.6)
#: The same per regime, further up: in dense traffic the real rates are reached only there, if at all.
REGIME_THRESHOLDS = (*THRESHOLDS, 3.2, 6.4)


def commonroad_columns(tracks: Tracks, lane_width: float = LANE_WIDTH, vehicle_length: float = LEADER_LENGTH) -> dict:
    """NGSIM-like columns (SI) of a CommonRoad scene: ``Local_Y`` along the road heading; ``Lane_ID`` the
    lanelet whose centerline passes nearest (1-based; a lanelet's successor counts as another lane, so the row
    before each such step is left out of the observations as a lane change); ``v_Vel`` the speed; per row the
    nearest vehicle ahead whose centre lies within half a lane of the follower's heading line as ``Preceding``,
    with the distance between their centres as ``Space_Headway`` (front to front for vehicles of equal length;
    the scene files give no lengths, so ``v_Length`` is ``vehicle_length``). Rows without a velocity have NaN
    speeds."""
    along = tracks.x * np.cos(tracks.road_heading) + tracks.y * np.sin(tracks.road_heading)
    speed = np.hypot(tracks.vx, tracks.vy)
    heading = np.where(speed > 0.5, np.arctan2(tracks.vy, tracks.vx), tracks.road_heading)
    frames, inverse = np.unique(tracks.frame, return_inverse=True)
    order = np.argsort(inverse, kind="stable")
    counts = np.bincount(inverse, minlength=len(frames))
    slot = np.arange(len(order)) - np.repeat(np.cumsum(counts) - counts, counts)
    F, N = len(frames), int(counts.max())
    grid = np.full((F, N), -1)
    grid[inverse[order], slot] = order
    valid = grid >= 0
    g = np.maximum(grid, 0)
    dx, dy = tracks.x[g][:, None, :] - tracks.x[g][:, :, None], tracks.y[g][:, None, :] - tracks.y[g][:, :, None]
    h = heading[g][:, :, None]
    ahead = dx * np.cos(h) + dy * np.sin(h)  # [F, follower, other]
    side = -dx * np.sin(h) + dy * np.cos(h)
    ok = valid[:, :, None] & valid[:, None, :] & (ahead > 0) & (np.abs(side) < lane_width / 2)
    dist = np.where(ok, ahead, np.inf)
    nearest = dist.argmin(-1)
    found = np.isfinite(dist.min(-1)) & valid
    preceding = np.zeros(len(tracks), np.int64)
    spacing = np.zeros(len(tracks))
    rows = grid[found]
    preceding[rows] = tracks.vehicle_id[grid[found.nonzero()[0], nearest[found]]]
    spacing[rows] = dist.min(-1)[found]
    return {
        "Vehicle_ID": tracks.vehicle_id,
        "Frame_ID": tracks.frame,
        "Local_Y": along,
        "Lane_ID": _nearest_lane(tracks) + 1,
        "v_Vel": speed,
        "v_Length": np.full(len(tracks), vehicle_length),
        "Preceding": preceding,
        "Space_Headway": spacing,
    }


def _nearest_lane(tracks: Tracks) -> np.ndarray:
    """Index of the lane centerline (of ``tracks.lanes``) nearest to each row; 0 everywhere without a map."""
    if tracks.lanes is None:
        return np.zeros(len(tracks), np.int64)
    points = tracks.lanes.reshape(-1, 2)
    owner = np.repeat(np.arange(len(tracks.lanes)), tracks.lanes.shape[1])
    nearest = np.empty(len(tracks), np.int64)
    for start in range(0, len(tracks), 4096):  # [chunk, L * P] distances at a time
        xy = np.stack((tracks.x[start : start + 4096], tracks.y[start : start + 4096]), -1)
        nearest[start : start + 4096] = owner[((xy[:, None] - points[None]) ** 2).sum(-1).argmin(1)]
    return nearest


def _merge(parts: list[FollowingObservations]) -> FollowingObservations:
    """One set of observations from several files, vehicle ids made unique per file."""
    offset = np.cumsum([0] + [int(max(p.vehicle.max(), p.leader.max())) + 1 if len(p) else 0 for p in parts[:-1]])
    report = {}
    for p in parts:
        for k, v in p.report.items():
            report[k] = report.get(k, 0) + v
    merged = {k: np.concatenate([getattr(p, k) for p in parts]) for k in OBSERVED}
    merged["vehicle"] = np.concatenate([p.vehicle + o for p, o in zip(parts, offset)])
    merged["leader"] = np.concatenate([np.where(p.leader >= 0, p.leader + o, -1) for p, o in zip(parts, offset)])
    return FollowingObservations(**merged, report=report)


def _md5(path: Path) -> str:
    return hashlib.md5(path.read_bytes()).hexdigest()


def threshold_for_rate(
    rate: float, calibration: DriverCalibration, minutes: float = 3.0, seed: int = 0, progress=False
):
    """The MOBIL threshold whose simulated lane changes per vehicle-km (:func:`lane_change_rate`, pooled over the
    default traffic of :func:`~.simulated.regime_scenarios` with ``calibration``'s drivers) match ``rate``:
    simulated at :data:`THRESHOLDS`, interpolated in log-log. Returns it and the rates measured."""
    measured = []
    scenarios = regime_scenarios(minutes, seed, drivers=calibration).values()
    for threshold in tqdm(THRESHOLDS, desc="lane-change threshold", disable=not progress):
        runs = [lane_change_rate(simulate(dataclasses.replace(c, lane_change_threshold=threshold)).columns)
                for c in scenarios]  # fmt: skip
        changes, km = sum(r["lane_changes"] for r in runs), sum(r["vehicle_km"] for r in runs)
        measured.append(
            {"threshold": threshold, "lane_changes": changes, "vehicle_km": km, "per_vehicle_km": changes / km}
        )
    return _log_log_threshold(rate, np.array([m["per_vehicle_km"] for m in measured]), THRESHOLDS), measured


def _log_log_threshold(rate: float, rates: np.ndarray, thresholds) -> float:
    """The threshold at which ``rate`` lies among the ``rates`` simulated at ``thresholds``, interpolated in
    log-log (clamped at the ends of the grid)."""
    order = np.argsort(rates)
    return float(np.exp(np.interp(np.log(rate), np.log(rates[order]), np.log(np.asarray(thresholds)[order]))))


def thresholds_for_regime_rates(
    rates: dict, calibration: DriverCalibration, minutes: float = 3.0, seed: int = 0, progress=False
):
    """The MOBIL threshold per regime (free, synchronized, congested, of the spacing in the target lane) whose simulated
    lane changes per vehicle-km in that regime (:func:`~swift_pyg.sim.realism.lane_change_rates`, pooled over the
    default traffic with ``calibration``'s drivers) match ``rates[regime]``: simulated with each of
    :data:`REGIME_THRESHOLDS` in every regime, interpolated in log-log per regime (a driver's regime is local, so one
    regime's threshold hardly moves another's rate). Returns the three and the rates measured."""
    measured = []
    scenarios = regime_scenarios(minutes, seed, drivers=calibration).values()
    for threshold in tqdm(REGIME_THRESHOLDS, desc="lane-change thresholds", disable=not progress):
        runs = [trajectory_quantities(simulate(dataclasses.replace(c, lane_change_threshold=threshold)).columns)
                for c in scenarios]  # fmt: skip
        measured.append({"threshold": threshold, **lane_change_rates(concat_quantities(runs))})
    chosen = []
    for regime in REGIMES:
        r = np.array([m[regime] for m in measured])
        ok = np.isfinite(r) & (r > 0)
        if ok.sum() < 2:
            raise ValueError(f"thresholds_for_regime_rates: the simulations change lanes in the {regime} regime at "
                             f"fewer than two thresholds ({r.tolist()}); simulate more minutes")  # fmt: skip
        chosen.append(_log_log_threshold(rates[regime], r[ok], np.asarray(REGIME_THRESHOLDS)[ok]))
    return tuple(chosen), measured


def calibrate(
    ngsim: list[str | Path],
    commonroad: list[str | Path] = (),
    model: str = "idm",
    smooth_s: float = 1.0,
    min_rows: int = 50,
    minutes: float = 3.0,
    noise: bool = False,
    human: bool = False,
    regime_lane_changes: bool = False,
    command: str = "",
    progress: bool = True,
) -> DriverCalibration:
    """Fit per-vehicle ``model`` parameters to raw NGSIM files and CommonRoad scenes (speeds smoothed over
    ``smooth_s`` s on both), the Ornstein-Uhlenbeck driver noise to the fit's residuals
    (:func:`~swift_pyg.sim.noise.fit_acceleration_noise`; the drivers take it where ``noise``, and the source
    records it with the residuals' autocorrelation either way) and the MOBIL threshold to the NGSIM files'
    lane-change rate (:func:`threshold_for_rate`, ``minutes`` per simulated regime, with the drivers' noise).
    With ``human`` (IDM only) the drivers are human (:mod:`swift_pyg.sim.human`): their reaction time and each
    fitted vehicle's IDM parameters at it (:func:`~swift_pyg.sim.human_calibration.fit_reaction_time`), the
    gap error from the residuals (:func:`~swift_pyg.sim.human_calibration.fit_estimation_errors`) and the vehicles
    ahead they look at (:func:`~swift_pyg.sim.human_calibration.fit_anticipation`, on the rows whose leaders
    the files name or place), and their drift over time (:func:`~swift_pyg.sim.human_calibration.fit_drift`,
    taken where plausible, recorded either way); the other human settings keep the HDM's.
    With ``regime_lane_changes`` the MOBIL threshold is one per regime, matching the NGSIM files' rate in each
    (:func:`thresholds_for_regime_rates`)."""
    if human and model != "idm":
        raise ValueError(f"calibrate: human drivers follow the IDM, not {model!r}")
    ngsim, commonroad = [Path(p) for p in ngsim], [Path(p) for p in commonroad]
    if not ngsim:
        raise ValueError("calibrate needs at least one raw NGSIM file (the lane-change rate comes from them)")
    columns, parts, files = [], [], []
    for path in tqdm(ngsim + commonroad, desc="reading", disable=not progress):
        c = read_ngsim_columns(path) if path in ngsim else commonroad_columns(read_commonroad(path))
        obs = following_observations(c, smooth_s=smooth_s)
        if path in ngsim:
            columns.append(c)
        parts.append(obs)
        files.append({"file": path.name, "md5": _md5(path), "rows": len(c["Vehicle_ID"]), "observations": len(obs)})
    obs = _merge(parts)
    human_fit, modelled = {}, obs  # modelled: the rows the fit models, its residuals' rows
    if human:
        reaction = fit_reaction_time(obs, min_rows=min_rows)
        fit, modelled = reaction.fit, reaction.observations(obs)
        errors = fit_estimation_errors(obs, reaction)
        anticipation = fit_anticipation(obs, reaction, min_rows=min_rows)
        drift = fit_drift(obs, reaction, min_rows=min_rows)
        human_fit = {"reaction_time": [reaction.reaction_time, reaction.reaction_time],
                     "distance_error": round(errors["distance_error"], 4), "leaders": anticipation.leaders,
                     **({"drift": round(drift["drift"], 4)} if drift["plausible"] else {})}  # fmt: skip
    else:
        fit = fit_car_following(obs, model, min_rows=min_rows)
    r, window = acceleration_residuals(modelled, fit), smoothing_window(smooth_s)
    noise_fit = fit_acceleration_noise(r.acceleration, r.vehicle, r.frame, window, 1.0 / RECORD_HZ)
    noise_fit = {k: round(v, 4) if isinstance(v, float) else v for k, v in noise_fit.items()}
    lags = np.arange(1, 2 * window + 1)
    acf = autocorrelation(r.acceleration, r.vehicle, r.frame, lags)[0]
    residuals = {"std": round(float(r.acceleration.std()), 4), "ornstein_uhlenbeck": noise_fit,
                 "autocorrelation": {str(k): round(float(v), 4) for k, v in zip(lags, acf)}}  # fmt: skip
    noise = {model: noise_fit} if noise else {}
    rates = [lane_change_rate(c) for c in columns]
    changes, km = sum(r["lane_changes"] for r in rates), sum(r["vehicle_km"] for r in rates)
    fits = {model: {"names": list(fit.names), "samples": fit.params.round(4).tolist()}}
    calibration = DriverCalibration(model, fits, 0.0, {}, noise, human_fit)
    if regime_lane_changes:
        real = lane_change_rates(concat_quantities([trajectory_quantities(c) for c in columns]))
        threshold, measured = thresholds_for_regime_rates(real, calibration, minutes, progress=progress)
        threshold = [round(t, 4) for t in threshold]
    else:
        threshold, measured = threshold_for_rate(changes / km, calibration, minutes, progress=progress)
        threshold = round(threshold, 4)
    source = {
        "command": command,
        "files": files,
        "smooth_s": smooth_s,
        "observations": obs.report,
        "fit": fit.summary(),
        "residuals": residuals,
        "lane_changes": {
            "changes": changes,
            "vehicle_km": km,
            "per_vehicle_km": changes / km,
            "simulated": measured,
            **({"per_regime": real} if regime_lane_changes else {}),
        },  # fmt: skip
    }
    if human:
        leaders = {"grid": list(anticipation.grid), "rows": anticipation.rows, "vehicles": len(anticipation.cost),
                   "pooled_median_residual": anticipation.pooled.round(5).tolist()}  # fmt: skip
        source["human"] = {**errors, "reaction_time_grid": list(reaction.grid), "anticipation": leaders, "drift": drift,
                           "pooled_median_residual": reaction.pooled.round(5).tolist()}  # fmt: skip
    return DriverCalibration(model, fits, threshold, source, noise, human_fit)
