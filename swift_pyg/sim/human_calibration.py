r"""Fitting the human driver model (:mod:`.human`) to trajectories: each driver's reaction time, and the size of
the estimation errors the fit leaves.

1. :func:`lagged_observations`: the car-following observations (:func:`~.calibration.following_observations`)
   seen with a reaction time of ``lag`` frames: each row's acceleration against the situation ``lag`` frames
   before, anticipated over the lag as the HDM's driver does (:func:`~.human.perceived`): the gap less the lag
   times the approach rate, the speed plus the lag times the acceleration that led to it.
2. :func:`fit_reaction_time`: per vehicle, the IDM fitted (:func:`~.calibration.fit_car_following`) at every lag
   of a grid, the lag of the smallest robust cost its reaction time; the IDM parameters at that lag are its fit.
3. :func:`fit_estimation_errors`: the relative gap error :math:`V_s` whose effect on the acceleration matches the
   residuals' spread, :math:`V_s \approx \mathrm{std}(r / (s \, \partial a / \partial s))` over the rows (the
   linear effect of :math:`s e^{V_s w_s}` on the IDM), and their correlation time (the residuals'
   Ornstein-Uhlenbeck fit, :func:`~.noise.fit_acceleration_noise`). The approach-rate error is not told apart
   from it by this estimate and keeps the HDM's value.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .calibration import (
    CarFollowingFit,
    FollowingObservations,
    _row_lookup,
    acceleration_residuals,
    fit_car_following,
)
from .noise import fit_acceleration_noise
from .simulator import RECORD_HZ

#: The reaction times (s) :func:`fit_reaction_time` tries by default: 0 to 2 s in steps of 0.1 s.
REACTION_GRID = tuple(round(0.1 * k, 1) for k in range(21))


def lagged_observations(obs: FollowingObservations, lag: int, hz: float = RECORD_HZ) -> FollowingObservations:
    """``obs`` with each row's speed, gap and leader speed those of the same vehicle ``lag`` frames before,
    anticipated over the lag (see the module docstring); rows whose earlier frames are not observed are left out
    (counted in the report as ``no observation lag frames before``)."""
    if lag == 0:
        return obs
    frames = int(obs.frame.max()) + 2
    key = obs.vehicle.astype(np.int64) * frames + obs.frame
    then = _row_lookup(key, key - lag)
    before = _row_lookup(key, key - lag - 1)  # the row whose acceleration led to the speed of then
    keep = (then >= 0) & (before >= 0)
    t, b = then[keep], before[keep]
    lag_s = lag / hz
    dv = obs.speed[t] - obs.leader_speed[t]
    speed = np.maximum(obs.speed[t] + lag_s * obs.acceleration[b], 0.0)
    report = {**obs.report, f"no observation {lag} frames before": int((~keep).sum())}
    return FollowingObservations(obs.vehicle[keep], obs.frame[keep], speed, obs.gap[t] - lag_s * dv, speed - dv,
                                 obs.acceleration[keep], report)  # fmt: skip


@dataclass
class ReactionTimeFit:
    """Per vehicle: its reaction time (s), the IDM fitted at it (``fit``) and the cost at every lag of ``grid``
    (``cost [V, G]``, the robust cost per row; NaN where a lag left the vehicle too few rows)."""

    reaction_time: np.ndarray
    fit: CarFollowingFit
    grid: tuple
    cost: np.ndarray


def fit_reaction_time(obs: FollowingObservations, grid=REACTION_GRID, hz: float = RECORD_HZ, **fit_options):
    """Each vehicle's reaction time: the lag of ``grid`` (s) whose IDM fit has the smallest mean squared
    acceleration error over its rows; ``fit_options`` go to :func:`~.calibration.fit_car_following`. Only
    vehicles fitted at every lag are kept (their rows then differ by the few frames the longest lag needs)."""
    fits = [fit_car_following(lagged_observations(obs, int(round(g * hz)), hz), "idm", **fit_options) for g in grid]
    common = fits[0].vehicle
    for fit in fits[1:]:
        common = np.intersect1d(common, fit.vehicle)
    rows = [_row_lookup(fit.vehicle, common) for fit in fits]
    cost = np.stack([fit.rmse[r] for fit, r in zip(fits, rows, strict=True)], 1)
    best = cost.argmin(1)
    params = np.stack([fits[g].params[rows[g][i]] for i, g in enumerate(best)]) if len(common) else np.zeros((0, 5))
    chosen = CarFollowingFit("idm", common, params, np.array([fits[g].rows[rows[g][i]] for i, g in enumerate(best)]),
                             cost[np.arange(len(common)), best], fits[0].report)  # fmt: skip
    return ReactionTimeFit(np.asarray(grid)[best], chosen, tuple(grid), cost)


def fit_estimation_errors(obs: FollowingObservations, fit: ReactionTimeFit, hz: float = RECORD_HZ) -> dict:
    """The HDM's gap error :math:`V_s` and error correlation time (s) that the residuals of ``fit`` suggest (see
    the module docstring), with the rows they rest on."""
    lags = np.rint(fit.reaction_time * hz).astype(int)
    parts = []
    for lag in np.unique(lags):
        seen = lagged_observations(obs, int(lag), hz)
        seen = seen.select(np.isin(seen.vehicle, fit.fit.vehicle[lags == lag]) & np.isfinite(seen.leader_speed))
        residual = acceleration_residuals(seen, fit.fit)
        p = {k: fit.fit.params[_row_lookup(fit.fit.vehicle, seen.vehicle), i] for i, k in enumerate(fit.fit.names)}
        s_star = p["s0"] + np.maximum(seen.speed * p["T"] + seen.speed * (seen.speed - seen.leader_speed)
                                      / (2 * np.sqrt(p["a"] * p["b"])), 0.0)  # fmt: skip
        # d a / d ln s of the IDM, 2 a (s* / s)^2: the acceleration a relative gap error moves
        scale = 2 * p["a"] * (s_star / np.maximum(seen.gap, 0.1)) ** 2
        usable = scale > MIN_SENSITIVITY
        parts.append((residual.acceleration[usable] / scale[usable], seen.vehicle[usable], seen.frame[usable]))
    relative, vehicle, frame = (np.concatenate(values) for values in zip(*parts, strict=True))
    order = np.lexsort((frame, vehicle))
    noise = fit_acceleration_noise(relative[order], vehicle[order], frame[order], dt=1.0 / hz)
    return {"distance_error": float(np.std(relative)), "error_time": noise["tau"], "rows": int(len(relative))}


#: The least acceleration (m/s^2) per unit of relative gap error a row needs to tell the gap error (below it the
#: driver hardly reacts to the gap: free driving).
MIN_SENSITIVITY = 0.05
