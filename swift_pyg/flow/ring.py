"""Numerical check of Theorem 2: the OVM on a ring road, started from a perturbed homogeneous state.

All rings (one per spacing) are integrated at once with classical Runge-Kutta (vectorized numpy); the
amplitude of the excited Fourier mode is followed over time and its exponential growth rate fitted.
"""

from __future__ import annotations

import numpy as np

from .ovm import OptimalVelocityModel


def _accelerations(model: OptimalVelocityModel, x, v, ring_length):
    spacing = (np.roll(x, -1, axis=-1) - x) % ring_length[:, None]  # leader of n is n + 1
    return model.a * (model.V(spacing) - v)


def ring_road(
    model: OptimalVelocityModel,
    spacings,
    n_vehicles: int = 40,
    mode: int = 1,
    amplitude: float = 1e-3,
    duration: float = 300.0,
    dt: float = 0.1,
) -> dict:
    """Simulate OVM rings of ``n_vehicles`` at each homogeneous spacing and measure the mode's growth.

    Vehicle n starts at ``n s0 + amplitude cos(k n)`` with ``k = 2 pi mode / n_vehicles`` at speed V(s0).
    Returns ``k``, ``times [T]``, ``amplitude [S, T]`` (modulus of the mode's Fourier coefficient) and
    ``growth [S]``: the least-squares slope of its logarithm over the second half of the run (1/s), to be
    compared with :meth:`OptimalVelocityModel.growth_rate` (``Re lambda_+(k)``).
    """
    s0 = np.asarray(spacings, dtype=np.float64)
    n = np.arange(n_vehicles)
    k = 2 * np.pi * mode / n_vehicles
    ring_length = s0 * n_vehicles
    x = n * s0[:, None] + amplitude * np.cos(k * n)
    v = np.broadcast_to(model.V(s0)[:, None], x.shape).copy()
    phase = np.exp(-1j * k * n)
    steps = int(round(duration / dt))
    times = np.arange(steps + 1) * dt
    amp = np.empty((len(s0), steps + 1))

    def mode_amplitude(x, t):
        y = x - (n * s0[:, None] + model.V(s0)[:, None] * t)
        return np.abs(y @ phase) * 2 / n_vehicles

    amp[:, 0] = mode_amplitude(x, 0.0)
    for i in range(steps):
        k1x, k1v = v, _accelerations(model, x, v, ring_length)
        k2x, k2v = v + 0.5 * dt * k1v, _accelerations(model, x + 0.5 * dt * k1x, v + 0.5 * dt * k1v, ring_length)
        k3x, k3v = v + 0.5 * dt * k2v, _accelerations(model, x + 0.5 * dt * k2x, v + 0.5 * dt * k2v, ring_length)
        k4x, k4v = v + dt * k3v, _accelerations(model, x + dt * k3x, v + dt * k3v, ring_length)
        x = x + dt / 6 * (k1x + 2 * k2x + 2 * k3x + k4x)
        v = v + dt / 6 * (k1v + 2 * k2v + 2 * k3v + k4v)
        amp[:, i + 1] = mode_amplitude(x, times[i + 1])
    late = times >= duration / 2
    growth = np.polyfit(times[late], np.log(amp[:, late]).T, 1)[0]
    return {"k": k, "times": times, "amplitude": amp, "growth": growth}
