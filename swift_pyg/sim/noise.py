r"""Driver noise: an Ornstein-Uhlenbeck acceleration term on top of the car-following model (a stochastic IDM
or OVM in the sense of Treiber, Kesting & Helbing 2006), and its estimate from real trajectories.

Each driver's acceleration is :math:`\dot v = f(v, s, \Delta v) + \xi`, with :math:`\xi` an Ornstein-Uhlenbeck
process of stationary standard deviation :math:`\sigma` and correlation time :math:`\tau`, stepped exactly:

.. math:: \xi_{k+1} = \phi\,\xi_k + \sigma \sqrt{1 - \phi^2}\,\varepsilon_k, \quad \phi = e^{-\Delta t / \tau},
    \quad \varepsilon_k \sim \mathcal N(0, 1).

Real accelerations are taken from speeds averaged over :math:`W` frames (:func:`~.calibration.moving_average`),
and the difference of two such averages is the :math:`W`-frame average of the per-frame accelerations. So the
residuals of a car-following fit (observed minus fitted acceleration) estimate the *averaged* noise, and
:func:`fit_acceleration_noise` inverts that average: it matches the residuals' variance and their
autocorrelation at lag :math:`W` (the first lag at which averaging alone leaves none) to those of a
:math:`W`-frame average of the process (:func:`averaged_autocovariance`). The residuals hold whatever the
model does not describe, measurement noise included; the estimate does not tell them apart.
"""

from __future__ import annotations

import numpy as np


def ou_step(state: np.ndarray, rng: np.random.Generator, sigma: float, tau: float, dt: float) -> np.ndarray:
    """One exact step of length ``dt`` of the Ornstein-Uhlenbeck process (stationary std ``sigma``, correlation
    time ``tau``; ``tau = 0``: white noise) for every entry of ``state``."""
    phi = np.exp(-dt / tau) if tau > 0 else 0.0
    return phi * state + sigma * np.sqrt(1.0 - phi * phi) * rng.standard_normal(state.shape)


def averaged_autocovariance(phi: float | np.ndarray, sigma: float, window: int, lag: int) -> np.ndarray:
    r"""Autocovariance at ``lag`` of the ``window``-frame moving average of an AR(1) series (coefficient
    ``phi``, stationary std ``sigma``):
    :math:`\frac{\sigma^2}{W^2} \sum_{d=-(W-1)}^{W-1} (W - |d|)\,\phi^{|\ell + d|}`."""
    d = np.arange(-(window - 1), window)
    phi = np.asarray(phi, float)[..., None]
    return sigma**2 / window**2 * ((window - np.abs(d)) * phi ** np.abs(lag + d)).sum(-1)


def autocorrelation(values: np.ndarray, vehicle: np.ndarray, frame: np.ndarray, lags) -> tuple[np.ndarray, np.ndarray]:
    """Autocorrelation of ``values`` at each of ``lags`` (frames), pooled over vehicles: over the pairs of rows of
    one vehicle that many frames apart, about the overall mean; and the number of pairs of each lag."""
    values, vehicle, frame = (np.asarray(a) for a in (values, vehicle, frame))
    lags = np.asarray(lags, np.int64)
    if len(values) < 2:
        raise ValueError(f"autocorrelation: {len(values)} value(s), need at least 2")
    if not np.isfinite(values).all():
        raise ValueError("autocorrelation: values must be finite")
    keys = vehicle.astype(np.int64) * (int(frame.max()) + int(lags.max()) + 1) + frame.astype(np.int64)
    order = np.argsort(keys)
    centred = values - values.mean()
    variance = float((centred**2).mean())
    out, pairs = np.zeros(len(lags)), np.zeros(len(lags), np.int64)
    for i, lag in enumerate(lags):  # a handful of lags, each vectorized over all rows
        later = np.minimum(np.searchsorted(keys[order], keys + lag), len(keys) - 1)
        paired = keys[order][later] == keys + lag
        pairs[i] = paired.sum()
        if pairs[i] and variance > 0:
            out[i] = (centred[paired] * centred[order][later[paired]]).mean() / variance
    return out, pairs


def fit_acceleration_noise(
    residual: np.ndarray, vehicle: np.ndarray, frame: np.ndarray, window: int = 1, dt: float = 0.1
) -> dict:
    """``sigma`` (m/s²) and ``tau`` (s) of the Ornstein-Uhlenbeck noise whose ``window``-frame average has the
    variance and lag-``window`` autocorrelation (:func:`autocorrelation`) of ``residual``, with the counts they
    rest on and that autocorrelation. ``window=1``: unsmoothed accelerations. An autocorrelation at or below
    zero, which no averaged Ornstein-Uhlenbeck process has (noise on the measured speeds gives a negative one),
    gives ``tau = 0``: white noise."""
    lag = max(int(window), 1)
    (target,), (pairs,) = autocorrelation(residual, vehicle, frame, [lag])
    if pairs < 2:
        raise ValueError(f"fit_acceleration_noise: fewer than 2 pairs of rows {lag} frame(s) apart")
    rho = lambda p: averaged_autocovariance(p, 1.0, window, lag) / averaged_autocovariance(p, 1.0, window, 0)  # noqa: E731
    low, high = 0.0, 1.0 - 1e-12
    if target <= rho(low):
        phi = 0.0
    else:  # the averaged process's autocorrelation rises with phi: bisection over (0, 1)
        for _ in range(60):
            mid = 0.5 * (low + high)
            low, high = (mid, high) if rho(mid) < target else (low, mid)
        phi = 0.5 * (low + high)
    variance = float(np.var(residual))
    sigma = float(np.sqrt(variance / averaged_autocovariance(phi, 1.0, window, 0)))
    tau = float(-dt / np.log(phi)) if phi > 0 else 0.0
    return {"sigma": sigma, "tau": tau, "rows": int(len(residual)), "pairs": int(pairs), "window": window,
            "autocorrelation": float(target)}  # fmt: skip
