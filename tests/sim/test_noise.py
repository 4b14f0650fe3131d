import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from swift_pyg.sim import SimConfig, simulate
from swift_pyg.sim.calibration import (
    CarFollowingFit,
    acceleration_residuals,
    following_observations,
    moving_average,
    smoothing_window,
)
from swift_pyg.sim.car_following import PARAMETERS
from swift_pyg.sim.noise import autocorrelation, averaged_autocovariance, fit_acceleration_noise, ou_step
from swift_pyg.sim.simulator import config_key


def _ou_paths(sigma, tau, vehicles, frames, dt=0.1, seed=0):
    """[vehicles, frames] stationary Ornstein-Uhlenbeck paths."""
    rng = np.random.default_rng(seed)
    x = np.empty((vehicles, frames))
    x[:, 0] = sigma * rng.standard_normal(vehicles)
    for k in range(1, frames):
        x[:, k] = ou_step(x[:, k - 1], rng, sigma, tau, dt)
    return x


def test_ou_step_keeps_the_stationary_law_and_decorrelates_at_the_correlation_time():
    x = _ou_paths(0.5, 2.0, 20000, 21)
    np.testing.assert_allclose(x.std(0), 0.5, rtol=0.03)
    corr = np.corrcoef(x[:, 0], x[:, 20])[0, 1]  # 2 s apart: e^{-1}
    assert abs(corr - np.exp(-1.0)) < 0.02
    white = ou_step(np.zeros(20000), np.random.default_rng(1), 0.5, 0.0, 0.1)
    np.testing.assert_allclose(white.std(), 0.5, rtol=0.03)


@settings(max_examples=60, deadline=None)
@given(st.floats(0.0, 0.99), st.integers(1, 12), st.integers(0, 20))
def test_averaged_autocovariance_is_the_double_sum_of_the_series_autocovariance(phi, window, lag):
    """Cov(mean of W frames, the same mean lag frames later) = W^-2 sum_i sum_j gamma(lag + i - j)."""
    gamma = lambda k: phi ** abs(k)  # noqa: E731
    brute = sum(gamma(lag + i - j) for i in range(window) for j in range(window)) / window**2
    np.testing.assert_allclose(averaged_autocovariance(phi, 1.0, window, lag), brute, rtol=1e-9, atol=1e-12)


@pytest.mark.parametrize("smooth_s", [0.0, 1.0])
def test_noise_fit_recovers_sigma_and_tau_through_the_speed_smoothing(smooth_s):
    """Accelerations of a known noise, integrated to speeds, smoothed and differenced as the calibration takes
    real ones (following_observations): the fit undoes the smoothing and finds sigma and tau within 5 %."""
    sigma, tau, dt = 0.6, 1.5, 0.1
    a = _ou_paths(sigma, tau, 400, 600, dt, seed=2)
    v = 20.0 + np.concatenate((np.zeros((400, 1)), np.cumsum(a, 1) * dt), 1)  # v_{k+1} = v_k + a_k dt
    vehicle = np.repeat(np.arange(400), 601)
    smoothed = moving_average(v.ravel(), vehicle, smoothing_window(smooth_s) // 2).reshape(400, 601)
    observed = np.diff(smoothed, axis=1) / dt
    frame = np.tile(np.arange(600), 400)
    fit = fit_acceleration_noise(observed.ravel(), vehicle.reshape(400, 601)[:, :600].ravel(), frame,
                                 smoothing_window(smooth_s), dt)  # fmt: skip
    assert fit["sigma"] == pytest.approx(sigma, rel=0.05) and fit["tau"] == pytest.approx(tau, rel=0.05)
    assert fit["rows"] == 400 * 600 and fit["pairs"] == 400 * (600 - smoothing_window(smooth_s))


def test_autocorrelation_pairs_rows_of_one_vehicle_only():
    x = _ou_paths(1.0, 0.5, 2000, 40)  # phi = e^{-0.2} per frame
    vehicle, frame = np.repeat(np.arange(2000), 40), np.tile(np.arange(40), 2000)
    acf, pairs = autocorrelation(x.ravel(), vehicle, frame, [1, 5, 39, 40])
    np.testing.assert_allclose(acf[:2], np.exp(-0.2 * np.array([1, 5])), atol=0.02)
    assert pairs.tolist() == [2000 * 39, 2000 * 35, 2000, 0] and acf[3] == 0.0
    shuffled = np.random.default_rng(0).permutation(len(vehicle))  # rows in any order
    np.testing.assert_allclose(autocorrelation(x.ravel()[shuffled], vehicle[shuffled], frame[shuffled], [1, 5])[0],
                               acf[:2])  # fmt: skip


def test_speed_noise_gives_a_negative_autocorrelation_and_white_driver_noise():
    """White noise on measured speeds, differenced after averaging over W frames, is anti-correlated at lag W:
    no driver noise has that, and the fit says so (tau 0)."""
    rng, window = np.random.default_rng(3), smoothing_window(1.0)
    v = 20.0 + 0.3 * rng.standard_normal((300, 401))
    vehicle = np.repeat(np.arange(300), 401)
    smoothed = moving_average(v.ravel(), vehicle, window // 2).reshape(300, 401)
    observed, frame = np.diff(smoothed, axis=1).ravel() / 0.1, np.tile(np.arange(400), 300)
    fit = fit_acceleration_noise(observed, vehicle.reshape(300, 401)[:, :400].ravel(), frame, window)
    assert fit["autocorrelation"] < -0.3 and fit["tau"] == 0.0  # -0.5 away from the tracks' ends


def test_noise_fit_names_what_it_cannot_use():
    with pytest.raises(ValueError, match="at least 2"):
        fit_acceleration_noise(np.zeros(1), np.zeros(1), np.zeros(1))
    with pytest.raises(ValueError, match="finite"):
        fit_acceleration_noise(np.array([0.1, np.nan]), np.zeros(2), np.arange(2))
    with pytest.raises(ValueError, match="pairs"):
        fit_acceleration_noise(np.array([0.1, 0.2]), np.arange(2), np.arange(2))  # two vehicles, one row each


def test_simulator_noise_is_what_the_calibration_recovers_from_its_output():
    """A noisy run, its accelerations against the car-following model of each driver's true parameters: the
    residuals are the simulated noise, and the fit recovers its sigma and tau within 5 %."""
    run = simulate(SimConfig(demand=2500.0, minutes=3.0, seed=4, acceleration_noise=(0.4, 1.0)))
    truth = run.drivers
    names = PARAMETERS["idm"]
    fit = CarFollowingFit("idm", truth["id"], np.stack([truth[k] for k in names], 1), truth["id"] * 0,
                          truth["id"] * 0.0, {})  # fmt: skip
    r = acceleration_residuals(following_observations(run.columns), fit)
    noise = fit_acceleration_noise(r.acceleration, r.vehicle, r.frame, 1, run.config.dt)
    assert noise["sigma"] == pytest.approx(0.4, rel=0.05) and noise["tau"] == pytest.approx(1.0, rel=0.05)


def test_noise_free_runs_are_unchanged_and_the_noise_is_in_the_key():
    a, b = simulate(SimConfig(minutes=0.5)), simulate(SimConfig(minutes=0.5, acceleration_noise=()))
    np.testing.assert_array_equal(a.columns["Local_Y"], b.columns["Local_Y"])
    noisy = simulate(SimConfig(minutes=0.5, acceleration_noise=(0.3, 1.0)))
    assert not np.array_equal(noisy.columns["v_Acc"][:1000], a.columns["v_Acc"][:1000])
    assert config_key(SimConfig())["acceleration_noise"] == ()
    assert config_key(SimConfig(acceleration_noise=(0.3, 1.0)))["acceleration_noise"] == (0.3, 1.0)
    with pytest.raises(ValueError, match="acceleration_noise"):
        SimConfig(acceleration_noise=(0.3,))
