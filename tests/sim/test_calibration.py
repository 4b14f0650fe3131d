import dataclasses
import json

import numpy as np
import pytest

from swift_pyg.sim import Drivers, SimConfig, simulate
from swift_pyg.sim.calibration import (
    DRIVER_CALIBRATIONS,
    CalibratedDrivers,
    DriverCalibration,
    fit_car_following,
    following_observations,
    kept_lane_changes,
    lane_change_rate,
    load_driver_calibration,
    moving_average,
)


@pytest.fixture(scope="module", params=["idm", "ovm"])
def run(request):
    """A run of heterogeneous drivers (the default spread) through free and dense traffic, with its truth."""
    return simulate(SimConfig(demand=4200.0, minutes=3.0, seed=3, car_following=request.param))


def test_fits_recover_each_simulated_drivers_parameters(run):
    """The simulator's own output, fitted per vehicle: each driver's true parameters come back within 5 % (all
    of them, also those every driver shares: OVM's s_c and width, IDM's b and s0). The data are noise-free, so
    the prior is made weaker than for measured data (prior_scale 10 instead of 1): it would otherwise hold a
    driver's parameter that their 30 s on the road barely move (a driver who never accelerates from low speed)
    near the prior's."""
    model = run.config.car_following
    fit = fit_car_following(following_observations(run.columns), model, min_rows=300, prior_scale=10.0)
    assert len(fit.vehicle) > 150
    truth = run.drivers
    row = np.searchsorted(truth["id"], fit.vehicle)
    assert (truth["id"][row] == fit.vehicle).all()
    for i, name in enumerate(fit.names):
        error = np.abs(fit.params[:, i] / truth[name][row] - 1)
        assert np.median(error) < 0.01, (name, np.median(error))
        assert (error < 0.05).mean() > 0.9, (name, (error < 0.05).mean())
    assert np.median(fit.rmse) < 0.05


def _columns(rows):
    names = ("Vehicle_ID", "Frame_ID", "Local_Y", "v_Vel", "Lane_ID", "Space_Headway")
    return {k: np.array(v, float) for k, v in zip(names, zip(*rows))}


def test_observations_find_the_files_leader_at_the_recorded_spacing_and_count_what_they_leave_out():
    # vehicle 1 follows 2 at 20 m (Preceding unknown); vehicle 3's Space_Headway names a leader not in the file
    rows = []
    for f in range(5):
        rows += [(1, f, 10.0 * f, 10.0 + f, 1, 20.0), (2, f, 20.0 + 10.0 * f, 12.0, 1, 0.0),
                 (3, f, 10.0 * f, 11.0, 2, 30.0)]  # fmt: skip
    obs = following_observations(_columns(rows))
    assert sorted(set(obs.vehicle)) == [1, 3]
    one = obs.vehicle == 1
    np.testing.assert_allclose(obs.leader_speed[one], 12.0)
    np.testing.assert_allclose(obs.acceleration[one], 10.0)  # +1 m/s per 0.1 s frame
    np.testing.assert_allclose(obs.gap[one], 20.0 - 4.5)  # the leader's length where the file gives none
    assert np.isnan(obs.leader_speed[obs.vehicle == 3]).all()
    assert obs.report["no leader (Space_Headway 0)"] == 5
    assert obs.report["last frame of a track or before a missing frame"] == 2
    assert obs.report["leader known"] == 4
    with pytest.raises(KeyError, match="Space_Headway"):
        following_observations({k: v for k, v in _columns(rows).items() if k != "Space_Headway"})


def test_moving_average_stays_within_runs_and_skips_nan():
    values = np.array([1.0, 2.0, 3.0, 10.0, 20.0, np.nan, 40.0])
    segment = np.array([0, 0, 0, 1, 1, 1, 1])
    out = moving_average(values, segment, 1)
    np.testing.assert_allclose(out[:5], [1.0, 2.0, 3.0, 10.0, 15.0])
    assert np.isnan(out[5]) and out[6] == 40.0
    assert moving_average(values, segment, 0) is values


def test_lane_changes_count_only_kept_lanes():
    vehicle = np.zeros(40, int)
    lane = np.array([1] * 10 + [2] * 2 + [1] * 8 + [2] * 20)  # a 2-frame excursion, then a change kept
    assert np.flatnonzero(kept_lane_changes(vehicle, lane, hold=10)).tolist() == [20]
    columns = {"Vehicle_ID": vehicle, "Frame_ID": np.arange(40), "Lane_ID": lane, "Local_Y": np.arange(40) * 2.5}
    rate = lane_change_rate(columns)
    assert rate["lane_changes"] == 1 and rate["vehicle_km"] == pytest.approx(39 * 2.5 / 1000)


def test_calibrated_drivers_draw_cars_from_the_fitted_vehicles():
    samples = ((25.0, 0.9, 1.1, 3.0, 2.5), (33.0, 1.6, 0.7, 2.0, 1.5))
    drivers = CalibratedDrivers(names=("v0", "T", "a", "b", "s0"), samples=samples)
    out = drivers.sample(np.random.default_rng(0), 500)
    car = out["cls"] != 3
    pairs = set(zip(out["v0"][car].tolist(), out["T"][car].tolist()))
    assert pairs == {(25.0, 0.9), (33.0, 1.6)}
    default = Drivers().sample(np.random.default_rng(0), 500)
    np.testing.assert_array_equal(out["length"], default["length"])  # lengths and trucks as the default's
    np.testing.assert_array_equal(out["v0"][~car], default["v0"][~car])


def test_calibration_files_round_trip_and_bad_ones_name_the_file(tmp_path):
    fits = {"idm": {"names": ["v0", "T", "a", "b", "s0"], "samples": [[30, 1, 1, 2, 2]]}}
    calibration = DriverCalibration("idm", fits, 0.3, {"command": "test"}, {"idm": {"sigma": 0.4, "tau": 2.0}})
    calibration.save(tmp_path / "c.json")
    again = load_driver_calibration(tmp_path / "c.json")
    assert again == calibration
    config = again.apply(SimConfig())
    assert config.lane_change_threshold == 0.3 and config.drivers.samples == ((30, 1, 1, 2, 2),)
    assert config.acceleration_noise == (0.4, 2.0)
    quiet = dataclasses.replace(calibration, acceleration_noise={})  # a file from before the noise model
    assert quiet.apply(SimConfig()).acceleration_noise == ()
    with pytest.raises(ValueError, match="not 'ovm'"):
        again.drivers("ovm")
    (tmp_path / "bad.json").write_text("{not json")
    with pytest.raises(ValueError, match="bad.json"):
        load_driver_calibration(tmp_path / "bad.json")
    with pytest.raises(FileNotFoundError, match="us101"):
        load_driver_calibration(tmp_path / "missing.json")


@pytest.mark.parametrize("name", sorted(DRIVER_CALIBRATIONS))
def test_the_shipped_calibrations_record_their_source(name):
    shipped, path = load_driver_calibration(name), DRIVER_CALIBRATIONS[name]
    source = json.loads(path.read_text())["source"]
    assert source["command"].startswith("swift-pyg calibrate") and path.name in source["command"]
    assert {f["file"] for f in source["files"]} >= {"trajectories-0750am-0805am.txt"}
    assert len(shipped.fits[shipped.model]["samples"]) == source["fit"]["vehicles"] > 100
    assert path.stat().st_size < 100_000
    assert bool(shipped.human) == ("--human" in source["command"])
    if shipped.human:  # the human settings fitted are the recorded fits' choices
        ahead = source["human"]["anticipation"]
        assert shipped.human["leaders"] == ahead["grid"][int(np.argmin(ahead["pooled_median_residual"]))]
        reaction = source["human"]["reaction_time_grid"][int(np.argmin(source["human"]["pooled_median_residual"]))]
        assert shipped.human["reaction_time"] == [reaction, reaction]
        assert shipped.apply(SimConfig()).human.leaders == shipped.human["leaders"]
