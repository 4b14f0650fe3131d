"""The human driver model's fit recovers what the simulator's human drivers were given."""

import numpy as np
import pytest

from swift_pyg.sim import HumanDriving, Road, SimConfig, simulate
from swift_pyg.sim.calibration import following_observations
from swift_pyg.sim.human_calibration import fit_estimation_errors, fit_reaction_time, lagged_observations

GRID = (0.0, 0.8, 0.9, 1.0, 1.1, 1.2)


def human_run(reaction: float, distance_error: float = 0.0, seed: int = 5):
    human = HumanDriving(reaction_time=(reaction, reaction), distance_error=distance_error, approach_error=0.0,
                         leaders=1, drift=0.0)  # fmt: skip
    config = SimConfig(road=Road(on_ramp=None), demand=4200.0, minutes=1.5, warmup_minutes=0.5, human=human, seed=seed)
    return simulate(config)


@pytest.fixture(scope="module")
def delayed():
    return human_run(1.0)


def test_lagged_observations_see_the_situation_lag_frames_before(delayed):
    obs = following_observations(delayed.columns)
    lagged = lagged_observations(obs, 5)
    row = len(lagged) // 2
    vehicle, frame = lagged.vehicle[row], lagged.frame[row]
    then = np.flatnonzero((obs.vehicle == vehicle) & (obs.frame == frame - 5))[0]
    before = np.flatnonzero((obs.vehicle == vehicle) & (obs.frame == frame - 6))[0]
    dv = obs.speed[then] - obs.leader_speed[then]
    assert lagged.gap[row] == pytest.approx(obs.gap[then] - 0.5 * dv)
    assert lagged.speed[row] == pytest.approx(obs.speed[then] + 0.5 * obs.acceleration[before])
    assert lagged.speed[row] - lagged.leader_speed[row] == pytest.approx(dv)
    assert len(lagged) < len(obs) and lagged.report["no observation 5 frames before"] == len(obs) - len(lagged)


def test_the_fit_recovers_each_drivers_reaction_time_and_parameters(delayed):
    fit = fit_reaction_time(following_observations(delayed.columns), GRID, min_rows=80)
    assert len(fit.reaction_time) > 30 and fit.cost.shape == (len(fit.reaction_time), len(GRID))
    assert np.median(fit.reaction_time) == 1.0 and np.mean(np.abs(fit.reaction_time - 1.0) <= 0.1) > 0.8
    truth = dict(zip(delayed.drivers["id"].tolist(), delayed.drivers["T"].tolist(), strict=True))
    fitted_T = fit.fit.params[:, fit.fit.names.index("T")]
    true_T = np.array([truth[v] for v in fit.fit.vehicle.tolist()])
    assert np.corrcoef(fitted_T, true_T)[0, 1] > 0.8
    # drivers without a reaction time: none is found
    exact = fit_reaction_time(following_observations(human_run(0.0).columns), (0.0, 0.5, 1.0), min_rows=80)
    assert np.median(exact.reaction_time) == 0.0


def test_the_gap_error_the_residuals_suggest_grows_with_the_one_given():
    fits = {}
    for error in (0.0, 0.1):
        obs = following_observations(human_run(0.5, error).columns)
        fits[error] = fit_estimation_errors(obs, fit_reaction_time(obs, (0.5,), min_rows=80))
    assert fits[0.1]["distance_error"] > 2 * fits[0.0]["distance_error"]
    assert 0.05 < fits[0.1]["distance_error"] < 0.2 and fits[0.1]["rows"] > 1000
