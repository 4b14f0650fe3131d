"""The human driver model's fit recovers what the simulator's human drivers were given."""

import numpy as np
import pytest

from swift_pyg.sim import HumanDriving, LaneDrop, Road, SimConfig, simulate
from swift_pyg.sim.calibration import acceleration_residuals, following_observations
from swift_pyg.sim.human_calibration import fit_estimation_errors, fit_reaction_time, lagged_observations

GRID = (0.0, 0.6, 1.0, 1.4)
#: (Levenberg-Marquardt iterations are capped below the fits' default where the lag, not the last digit of a
#: parameter, is under test: the same lags come out, in a fraction of the time.)
#: Dense traffic behind a lane drop: stop-and-go waves, the transients that tell a reaction time.
JAM = dict(road=Road(on_ramp=None, lane_drop=LaneDrop(1500.0)), demand=4800.0, minutes=1.0, warmup_minutes=1.0)


def human_run(reaction: float, distance_error: float = 0.0, seed: int = 5):
    human = HumanDriving(reaction_time=(reaction, reaction), distance_error=distance_error, approach_error=0.0,
                         leaders=1, drift=0.0)  # fmt: skip
    return simulate(SimConfig(**JAM, human=human, seed=seed))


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


def test_the_fit_recovers_the_drivers_reaction_time_and_parameters(delayed):
    obs = following_observations(delayed.columns)
    fit = fit_reaction_time(obs, GRID, min_rows=80, iterations=30)
    assert fit.reaction_time == 1.0 and len(fit.fit.vehicle) > 30
    assert fit.cost.shape == (len(fit.fit.vehicle), len(GRID))
    assert fit.pooled.argmin() == GRID.index(1.0) and fit.pooled[0] > 1.2 * fit.pooled.min()
    truth = dict(zip(delayed.drivers["id"].tolist(), delayed.drivers["T"].tolist(), strict=True))
    fitted_T = fit.fit.params[:, fit.fit.names.index("T")]
    true_T = np.array([truth[v] for v in fit.fit.vehicle.tolist()])
    # in a minute of stop-and-go the time gap, which matters at speed, is told only roughly
    assert np.corrcoef(fitted_T, true_T)[0, 1] > 0.5
    # the fit's residuals are those of the rows it models, the lagged ones: on the rows of the moment they are larger
    lagged, now = acceleration_residuals(fit.observations(obs), fit.fit), acceleration_residuals(obs, fit.fit)
    assert np.median(np.abs(lagged.acceleration)) < 0.8 * np.median(np.abs(now.acceleration))
    # another reaction time, found as well
    quicker = fit_reaction_time(following_observations(human_run(0.6).columns), GRID[:3], min_rows=80, iterations=15)
    assert quicker.reaction_time == 0.6


def test_the_gap_error_the_residuals_suggest_grows_with_the_one_given():
    fits = {}
    for error in (0.0, 0.1):
        obs = following_observations(human_run(0.6, error).columns)
        fits[error] = fit_estimation_errors(obs, fit_reaction_time(obs, (0.6,), min_rows=80, iterations=30))
    assert fits[0.1]["distance_error"] > 4 * fits[0.0]["distance_error"]
    assert 0.05 < fits[0.1]["distance_error"] < 0.15 and fits[0.1]["rows"] > 1000
