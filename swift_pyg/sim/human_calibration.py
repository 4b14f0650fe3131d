r"""Fitting the human driver model (:mod:`.human`) to trajectories: the drivers' reaction time, the size of the gap
errors the fit leaves, how many vehicles ahead they look at and how far their time gaps drift.

1. :func:`lagged_observations`: the car-following observations (:func:`~.calibration.following_observations`)
   seen with a reaction time of ``lag`` frames: each row's acceleration against the situation ``lag`` frames
   before, anticipated over the lag as the HDM's driver does (:func:`~.human.perceived`): the gap less the lag
   times the approach rate, the speed plus the lag times the acceleration that led to it.
2. :func:`fit_reaction_time`: the drivers' reaction time, one for all: per vehicle, the IDM fitted
   (:func:`~.calibration.fit_car_following`) at every lag of a grid and its median absolute residual (the median,
   as the rows around a lane change, where the leader changes within the lag, fit no lag); the lag of the smallest
   geometric mean of those over the vehicles is the reaction time, and each vehicle's IDM parameters there are its
   fit. One vehicle's costs alone hardly tell its own lag (they are flat while it keeps a steady gap); pooled over
   the vehicles they recover the simulator's (tests/sim/test_human_calibration.py).
3. :func:`fit_estimation_errors`: the relative gap error :math:`V_s` whose effect on the acceleration matches the
   residuals' spread, :math:`V_s \approx \mathrm{spread}(r / (s \, \partial a / \partial s))` over the rows (the
   linear effect of :math:`s e^{V_s w_s}` on the IDM), taken on each vehicle's running mean over
   :data:`PERSISTENT_S` (measurement noise, correlated over the speeds' smoothing, averages out of it; an error
   persisting for many seconds stays) and robust (1.4826 times the median absolute deviation, as a lane change
   leaves outliers). On the simulator's own human drivers it gives about two thirds of the error they were given
   (the fitted IDM parameters absorb the rest) and 0.007 for none. Neither the errors' correlation time (the
   residuals' Ornstein-Uhlenbeck fit gave under a second for the simulator's 20 s) nor the approach-rate error is
   told apart by this estimate: both keep the HDM's values.
4. :func:`fit_anticipation`: how many vehicles ahead the drivers look at (the HDM's spatial anticipation), one
   number for all, chosen as the reaction time is: the IDM with the HDM's interaction over the first n leaders
   (:func:`leader_chain`) fitted per vehicle for every n of a grid, on the same rows (those with every leader of
   the grid known), at the fitted reaction time.
5. :func:`fit_drift`: how much a driver's desired time gap drifts over time, from the IDM fitted on the halves of
   each track against the fit on its interleaved blocks (their difference is the drift, the fit's own noise
   cancelling); on the simulator's own drivers it recovers the drift they were given
   (tests/sim/test_human_calibration.py). An estimate above :data:`MAX_DRIFT` is flagged implausible: the time
   gaps then move faster or further than a slow drift does, which says that the model misses how the drivers vary,
   not how much they drift.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

import numpy as np

from .calibration import (
    OBSERVED,
    CarFollowingFit,
    FollowingObservations,
    _row_lookup,
    acceleration_residuals,
    fit_car_following,
    moving_average,
)
from .car_following import desired_gap
from .human import HumanDriving
from .simulator import RECORD_HZ

#: The reaction times (s) :func:`fit_reaction_time` tries by default: 0 to 2 s in steps of 0.1 s.
REACTION_GRID = tuple(round(0.1 * k, 1) for k in range(21))
#: The numbers of vehicles ahead :func:`fit_anticipation` tries by default (the HDM paper's drivers look at up to 5).
ANTICIPATION_GRID = (1, 2, 3, 4, 5)
#: The blocks (s) that :func:`fit_drift`'s interleaved halves alternate: long against the smoothing of the speeds and
#: the reaction time, short against the tracks.
DRIFT_BLOCK_S = 5.0
#: The largest drift :func:`fit_drift` calls plausible: a driver's desired time gap within a factor e of its own
#: at two standard deviations.
MAX_DRIFT = 0.5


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
    per_leader = (slice(None),) + (None,) * (obs.gap.ndim - 1)  # the own speed against each of J leaders
    dv = obs.speed[t][per_leader] - obs.leader_speed[t]
    speed = np.maximum(obs.speed[t] + lag_s * obs.acceleration[b], 0.0)
    report = {**obs.report, f"no observation {lag} frames before": int((~keep).sum())}
    return FollowingObservations(obs.vehicle[keep], obs.frame[keep], speed, obs.gap[t] - lag_s * dv,
                                 speed[per_leader] - dv, obs.acceleration[keep], obs.leader[t], obs.leader_length[t],
                                 report)  # fmt: skip


@dataclass
class ReactionTimeFit:
    """The drivers' ``reaction_time`` (s), the IDM fitted per vehicle at it (``fit``), and the median absolute
    acceleration residual (m/s²) of every vehicle at every lag of ``grid`` (``cost [V, G]``) with its geometric
    mean over the vehicles (``pooled [G]``, the criterion)."""

    reaction_time: float
    fit: CarFollowingFit
    grid: tuple
    cost: np.ndarray
    pooled: np.ndarray

    def observations(self, obs: FollowingObservations, hz: float = RECORD_HZ) -> FollowingObservations:
        """The rows of ``obs`` as the drivers saw them, :attr:`reaction_time` before (:func:`lagged_observations`):
        those :attr:`fit` models, hence those its residuals are taken on."""
        return lagged_observations(obs, int(round(self.reaction_time * hz)), hz)


def fit_reaction_time(obs: FollowingObservations, grid=REACTION_GRID, hz: float = RECORD_HZ, **fit_options):
    """The drivers' reaction time: the lag of ``grid`` (s) whose IDM fits leave the smallest geometric mean over the
    vehicles of their median absolute acceleration residuals (see the module docstring); ``fit_options`` go to
    :func:`~.calibration.fit_car_following`. The vehicles fitted at every lag are compared (their rows then differ
    by the few frames the longest lag needs) and kept."""
    best, fit, cost, pooled = _pooled_choice([lagged_observations(obs, int(round(g * hz)), hz) for g in grid],
                                             "fit_reaction_time", **fit_options)  # fmt: skip
    return ReactionTimeFit(float(grid[best]), fit, tuple(grid), cost, pooled)


def _pooled_choice(candidates: list[FollowingObservations], caller: str, **fit_options):
    """Of the observations of each candidate setting, the one whose per-vehicle IDM fits leave the smallest geometric
    mean over the vehicles (those fitted under every candidate) of their median absolute acceleration residuals.
    Returns its index, its fit on those vehicles, the costs ``[V, G]`` and their geometric means ``[G]``."""
    fits, medians = [], []
    for candidate in candidates:
        fits.append(fit_car_following(candidate, "idm", **fit_options))
        medians.append(_median_abs_residual(acceleration_residuals(candidate, fits[-1]), fits[-1].vehicle))
    common = fits[0].vehicle
    for fit in fits[1:]:
        common = np.intersect1d(common, fit.vehicle)
    if not len(common):
        raise ValueError(f"{caller}: no vehicle has enough rows under every candidate of the grid")
    rows = [_row_lookup(fit.vehicle, common) for fit in fits]
    cost = np.stack([m[r] for m, r in zip(medians, rows, strict=True)], 1)
    pooled = np.exp(np.log(np.maximum(cost, 1e-12)).mean(0))
    best = int(pooled.argmin())
    at, r = fits[best], rows[best]
    return best, CarFollowingFit("idm", common, at.params[r], at.rows[r], at.rmse[r], at.report), cost, pooled


def leader_chain(obs: FollowingObservations, depth: int) -> FollowingObservations:
    """``obs`` with ``gap`` and ``leader_speed`` ``[rows, depth]``: those to the j-th vehicle ahead, found through
    each leader's own row of ``obs`` at the same frame (the gap to the j-th leader is the gap to the (j-1)-th, its
    length and its gap to its leader). Where the chain breaks (a leader not known, or its row not in ``obs``) the
    gaps are inf and the speeds NaN from there on; ``report`` counts the rows without a j-th leader."""
    if not len(obs):
        raise ValueError("leader_chain: no observations")
    frames = int(obs.frame.max()) + 1
    row_of = lambda vehicle: np.where(  # noqa: E731 - the row of each vehicle at its row's frame, -1 where none
        vehicle >= 0, _row_lookup(obs.vehicle * frames + obs.frame, np.maximum(vehicle, 0) * frames + obs.frame), -1
    )
    gaps, speeds, report = [obs.gap], [obs.leader_speed], dict(obs.report)
    ahead, length = row_of(obs.leader), obs.leader_length
    for j in range(2, depth + 1):
        found = (ahead >= 0) & np.isfinite(gaps[-1])
        at = np.maximum(ahead, 0)
        found &= np.isfinite(obs.leader_speed[at])
        gaps.append(np.where(found, gaps[-1] + length + obs.gap[at], np.inf))
        speeds.append(np.where(found, obs.leader_speed[at], np.nan))
        report[f"leader {j} not known"] = int((~found).sum())
        ahead, length = np.where(found, row_of(obs.leader[at]), -1), obs.leader_length[at]
    return dataclasses.replace(obs, gap=np.stack(gaps, 1), leader_speed=np.stack(speeds, 1), report=report)


@dataclass
class AnticipationFit:
    """The vehicles ahead the drivers look at (``leaders``, the HDM's n_a), and as :class:`ReactionTimeFit` the
    per-vehicle costs of every candidate of ``grid`` (``cost [V, G]``), their geometric means (``pooled [G]``) and
    the rows compared (``rows``: those with every one of ``max(grid)`` leaders known)."""

    leaders: int
    grid: tuple
    cost: np.ndarray
    pooled: np.ndarray
    rows: int


def fit_anticipation(
    obs: FollowingObservations, reaction: ReactionTimeFit, grid=ANTICIPATION_GRID, hz: float = RECORD_HZ,
    **fit_options
) -> AnticipationFit:  # fmt: skip
    """The drivers' spatial anticipation: the number of vehicles ahead of ``grid`` whose IDM fits with the HDM's
    interaction over them (:func:`~.car_following.anticipated_interaction`), at ``reaction``'s reaction time, leave
    the smallest geometric mean of the vehicles' median absolute residuals, on the same rows for every candidate:
    those with ``max(grid)`` leaders known (:func:`leader_chain`)."""
    chain = leader_chain(obs, max(grid))
    chain = reaction.observations(chain.select(chain.known()), hz)
    if not len(chain):
        raise ValueError(f"fit_anticipation: no row has {max(grid)} leaders known ({chain.report})")
    sliced = [dataclasses.replace(chain, gap=chain.gap[:, :n], leader_speed=chain.leader_speed[:, :n]) for n in grid]
    best, _, cost, pooled = _pooled_choice(sliced, "fit_anticipation", **fit_options)
    return AnticipationFit(int(grid[best]), tuple(grid), cost, pooled, len(chain))


def _median_abs_residual(residual: FollowingObservations, vehicles: np.ndarray) -> np.ndarray:
    """The median of each of ``vehicles``' absolute residual accelerations (the lower median; inf without rows)."""
    group = _row_lookup(vehicles, residual.vehicle)
    order = np.lexsort((np.abs(residual.acceleration), group))
    group, value = group[order], np.abs(residual.acceleration)[order]
    counts = np.bincount(group[group >= 0], minlength=len(vehicles))
    start = np.searchsorted(group, np.arange(len(vehicles)))
    at = np.minimum(start + np.maximum(counts - 1, 0) // 2, len(value) - 1)
    return np.where(counts > 0, value[at], np.inf)


def fit_estimation_errors(obs: FollowingObservations, fit: ReactionTimeFit, hz: float = RECORD_HZ) -> dict:
    """The HDM's gap error :math:`V_s` that the residuals of ``fit`` suggest (see the module docstring), with the
    rows it rests on."""
    seen = fit.observations(obs, hz)
    seen = seen.select(np.isin(seen.vehicle, fit.fit.vehicle) & np.isfinite(seen.leader_speed))
    residual = acceleration_residuals(seen, fit.fit)
    p = {k: fit.fit.params[_row_lookup(fit.fit.vehicle, seen.vehicle), i] for i, k in enumerate(fit.fit.names)}
    s_star = desired_gap(seen.speed, seen.speed - seen.leader_speed, p)
    # d a / d ln s of the IDM, 2 a (s* / s)^2: the acceleration a relative gap error moves
    scale = 2 * p["a"] * (s_star / np.maximum(seen.gap, 0.1)) ** 2
    usable = scale > MIN_SENSITIVITY
    relative, vehicle, frame = residual.acceleration[usable] / scale[usable], seen.vehicle[usable], seen.frame[usable]
    order = np.lexsort((frame, vehicle))
    relative, vehicle, frame = relative[order], vehicle[order], frame[order]
    # the persistent part: each vehicle's running mean over PERSISTENT_S, which measurement noise (correlated over
    # the speeds' smoothing, about a second) averages out of and an error persisting for many seconds keeps
    run = np.cumsum(np.concatenate(([True], (vehicle[1:] != vehicle[:-1]) | (frame[1:] != frame[:-1] + 1))))
    persistent = moving_average(relative, run, int(round(PERSISTENT_S * hz / 2)))
    spread = robust_spread(persistent)
    return {"distance_error": float(spread), "rows": int(len(relative))}


def fit_drift(
    obs: FollowingObservations, reaction: ReactionTimeFit, drift_time: float = HumanDriving.drift_time,
    block_s: float = DRIFT_BLOCK_S, samples: int = 1000, seed: int = 0, hz: float = RECORD_HZ, **fit_options
) -> dict:  # fmt: skip
    r"""The drivers' drift over time, :math:`\sigma_d` of the desired time gap :math:`T e^{\sigma_d w_T}` (see
    :mod:`.human`), from how far each vehicle's IDM time gap moves within its track: fitted on the first and the
    second half of its rows (``sequential``, their mean times :math:`\Delta t` apart) and on alternating blocks of
    ``block_s`` seconds (``interleaved``, nearly the same mean time, so drift cancels while the fit's own noise on
    half the rows stays). With ``w_T`` an Ornstein-Uhlenbeck process of correlation time ``drift_time`` (kept: a
    track of a minute cannot tell it),

    .. math:: \sigma_d^2 = \frac{\mathrm{Var}(\Delta \ln T_\text{seq}) - \mathrm{Var}(\Delta \ln T_\text{int})}
        {2\, \overline{1 - e^{-\Delta t / \tau}}}

    (robust variances, 1.4826 times the median absolute deviation; 0 where negative), with the 5-95 % interval of
    ``samples`` bootstrap draws over the vehicles and ``plausible``: at most :data:`MAX_DRIFT`. Rows as
    :func:`fit_estimation_errors` takes them: lagged by the reaction time, leaders known."""
    seen = reaction.observations(obs, hz)
    seen = seen.select(seen.known())
    seen = seen.select(np.lexsort((seen.frame, seen.vehicle)))
    ids, start, counts = np.unique(seen.vehicle, return_index=True, return_counts=True)
    rank = np.arange(len(seen)) - np.repeat(start, counts)
    second = rank >= np.repeat(counts // 2, counts)
    elapsed = (seen.frame - np.repeat(seen.frame[start], counts)) / hz
    odd = (elapsed // block_s).astype(np.int64) % 2 == 1
    # each row twice: in its half (parts 0, 1) and in its blocks (parts 2, 3), each part fitted as a vehicle of its own
    halves = dataclasses.replace(seen, vehicle=seen.vehicle * 4 + second)
    blocks = dataclasses.replace(seen, vehicle=seen.vehicle * 4 + 2 + odd)
    parts = fit_car_following(_concatenated(halves, blocks), "idm", **fit_options)
    log_T = np.log(parts.params[:, parts.names.index("T")])
    at = np.stack([_row_lookup(parts.vehicle, ids * 4 + k) for k in range(4)], 1)
    fitted = (at >= 0).all(1)
    at = at[fitted]
    sequential, interleaved = log_T[at[:, 1]] - log_T[at[:, 0]], log_T[at[:, 3]] - log_T[at[:, 2]]
    half = np.searchsorted(ids, seen.vehicle) * 2 + second  # each row's (vehicle, half)
    mean_time = np.bincount(half, elapsed, 2 * len(ids)) / np.maximum(np.bincount(half, minlength=2 * len(ids)), 1)
    separation = (mean_time[1::2] - mean_time[0::2])[fitted]
    if len(separation) < 10:
        raise ValueError(f"fit_drift: {len(separation)} vehicles fitted on both halves and both block sets (need 10)")
    # the estimate on every vehicle (row 0) and on bootstrap draws of them
    draws = np.concatenate((np.arange(len(separation))[None], np.random.default_rng(seed).integers(
        0, len(separation), (samples, len(separation)))))  # fmt: skip
    excess = robust_spread(sequential[draws], 1) ** 2 - robust_spread(interleaved[draws], 1) ** 2
    drift = np.sqrt(np.maximum(excess, 0.0) / (2 * np.mean(1 - np.exp(-separation[draws] / drift_time), 1)))
    return {"drift": float(drift[0]), "plausible": bool(drift[0] <= MAX_DRIFT),
            "interval_5_95": np.percentile(drift[1:], (5, 95)).round(4).tolist(),
            "drift_time": drift_time, "vehicles": int(len(separation)), "separation_s": float(np.median(separation)),
            "spread_sequential": float(robust_spread(sequential)),
            "spread_interleaved": float(robust_spread(interleaved))}  # fmt: skip


def robust_spread(values: np.ndarray, axis=None) -> np.ndarray:
    """1.4826 times the median absolute deviation: the standard deviation of normal values, robust to outliers."""
    centre = np.median(values, axis, keepdims=True)
    return 1.4826 * np.median(np.abs(values - centre), axis)


def _concatenated(*parts: FollowingObservations) -> FollowingObservations:
    """The rows of ``parts`` one after another (the first one's report)."""
    return FollowingObservations(**{k: np.concatenate([getattr(p, k) for p in parts]) for k in OBSERVED},
                                 report=dict(parts[0].report))  # fmt: skip


#: The span (s) over which the residuals are averaged before their spread is taken: longer than the correlation of
#: measurement noise on smoothed speeds, shorter than the estimation errors' (the HDM's are about 20 s).
PERSISTENT_S = 5.0
#: The least acceleration (m/s^2) per unit of relative gap error a row needs to tell the gap error (below it the
#: driver hardly reacts to the gap: free driving).
MIN_SENSITIVITY = 0.05
