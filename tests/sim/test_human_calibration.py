"""The human driver model's fit recovers what the simulator's human drivers were given."""

import numpy as np
import pytest

from swift_pyg.sim import HumanDriving, LaneDrop, Road, SimConfig, simulate
from swift_pyg.sim.calibration import acceleration_residuals, following_observations
from swift_pyg.sim.human_calibration import (
    fit_anticipation,
    fit_drift,
    fit_estimation_errors,
    fit_reaction_time,
    lagged_observations,
    leader_chain,
)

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


def test_the_leader_chain_holds_the_gaps_and_speeds_of_the_vehicles_further_ahead(delayed):
    obs = following_observations(delayed.columns)
    chain = leader_chain(obs, 3)
    assert chain.gap.shape == (len(obs), 3) and np.array_equal(chain.gap[:, 0], obs.gap)
    c = delayed.columns
    row = {(v, f): k for k, (v, f) in enumerate(zip(c["Vehicle_ID"].tolist(), c["Frame_ID"].tolist(), strict=True))}
    checked = 0
    for k in np.flatnonzero(np.isfinite(chain.gap[:, 2]))[::997]:
        own, first = row[obs.vehicle[k], obs.frame[k]], row[obs.leader[k], obs.frame[k]]
        second = row[c["Preceding"][first], obs.frame[k]]
        third = row[c["Preceding"][second], obs.frame[k]]
        for j, lead in ((1, second), (2, third)):  # the gap from own front to that leader's rear, and its speed
            assert chain.gap[k, j] == pytest.approx(c["Local_Y"][lead] - c["v_Length"][lead] - c["Local_Y"][own])
            assert chain.leader_speed[k, j] == pytest.approx(c["v_Vel"][lead])
        checked += 1
    assert checked > 20
    # a broken chain: inf from there on, and counted
    broken = ~np.isfinite(chain.gap[:, 1])
    assert broken.any() and not np.isfinite(chain.gap[broken, 2]).any()
    assert chain.report["leader 2 not known"] == int(broken.sum())


def test_the_fit_recovers_how_many_vehicles_ahead_the_drivers_look_at(delayed):
    human = HumanDriving(reaction_time=(0.6, 0.6), distance_error=0.0, approach_error=0.0, leaders=3, drift=0.0)
    for run, reaction, leaders in ((simulate(SimConfig(**JAM, human=human, seed=5)), 0.6, 3), (delayed, 1.0, 1)):
        obs = following_observations(run.columns)
        fit = fit_anticipation(obs, fit_reaction_time(obs, (reaction,), min_rows=80, iterations=15), (1, 3),
                               min_rows=80, iterations=15)  # fmt: skip
        assert fit.leaders == leaders and fit.pooled.max() > 1.5 * fit.pooled.min()
        assert fit.cost.shape[1] == 2 and fit.rows > 0.8 * len(obs)


def test_the_fit_recovers_how_far_the_drivers_time_gaps_drift():
    jam = {**JAM, "minutes": 2.0}  # tracks of about a minute
    fits = {}
    for drift in (0.0, 0.3):
        human = HumanDriving(reaction_time=(0.6, 0.6), distance_error=0.0, approach_error=0.0, leaders=1, drift=drift,
                             drift_time=60.0)  # fmt: skip
        obs = following_observations(simulate(SimConfig(**jam, human=human, seed=5)).columns)
        reaction = fit_reaction_time(obs, (0.6,), min_rows=80, iterations=20)
        fits[drift] = fit_drift(obs, reaction, drift_time=60.0, samples=200, min_rows=50, iterations=20)
    low, high = fits[0.3]["interval_5_95"]
    assert 0.2 < fits[0.3]["drift"] < 0.4 and low < 0.3 < high and fits[0.3]["plausible"]
    assert fits[0.0]["drift"] < 0.1 < low  # none: the fit's own bias, well below the drift given
    assert fits[0.3]["spread_sequential"] > 1.5 * fits[0.3]["spread_interleaved"] and fits[0.3]["vehicles"] > 100
