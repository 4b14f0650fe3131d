import numpy as np
import pytest

from swift_pyg.data import WindowConfig, read_ngsim, simulation_scenes, write_ngsim_raw
from swift_pyg.sim import LaneDrop, OnRamp, Road, SimConfig, simulate, space_time_speed

CONGESTED = dict(road=Road(on_ramp=OnRamp(demand=900.0), lane_drop=LaneDrop(1500.0)), demand=4800.0)


@pytest.fixture(scope="module")
def free_run():
    return simulate(SimConfig(road=Road(on_ramp=None), demand=1200.0, minutes=4.0, seed=3))


@pytest.fixture(scope="module")
def jam_run():
    return simulate(SimConfig(minutes=6.0, seed=1, **CONGESTED))


def gaps(columns):
    """Bumper-to-bumper gaps of every recorded vehicle to its leader."""
    key = columns["Frame_ID"] * 100 + columns["Lane_ID"]
    order = np.lexsort((columns["Local_Y"], key))
    y, length, k = columns["Local_Y"][order], columns["v_Length"][order], key[order]
    same = k[1:] == k[:-1]
    return (y[1:] - length[1:] - y[:-1])[same]


def stops_after_going(columns, stopped=0.5, going=3.0):
    """Per vehicle, how often it comes to a stop after having driven faster than ``going``."""
    order = np.lexsort((columns["Frame_ID"], columns["Vehicle_ID"]))
    vid, v = columns["Vehicle_ID"][order], columns["v_Vel"][order]
    counts = []
    for speeds in np.split(v, np.flatnonzero(np.diff(vid)) + 1):
        state = np.where(speeds < stopped, 1, np.where(speeds > going, 2, 0))
        state = state[state > 0]
        counts.append(int(((state[1:] == 1) & (state[:-1] == 2)).sum()))
    return np.array(counts)


def test_low_demand_stays_near_free_flow_speed(free_run):
    c, s = free_run.columns, free_run.summary
    assert s["still_queued"] == 0 and s["inserted"] == s["arrived"]
    desired = free_run.config.drivers.v0
    assert np.mean(c["v_Vel"]) > 0.85 * desired
    speed, count = space_time_speed(c, 100.0, 30.0)
    assert np.nanmin(speed[count > 20]) > 0.7 * desired
    assert stops_after_going(c).sum() == 0


def test_high_demand_has_a_standing_jam_with_stop_and_go(jam_run):
    c = jam_run.columns
    per_lane = [space_time_speed(c, 50.0, 10.0, lanes=[lane]) for lane in (1, 2, 3)]
    near_zero = [(speed[count > 10] < 1.0).sum() for speed, count in per_lane]
    assert sum(near_zero) > 20, f"speeds near zero in cells of the lanes' space-time diagrams: {near_zero}"
    speed, count = space_time_speed(c, 50.0, 10.0)
    busy = count > 30
    assert (speed[busy] < 5.0).mean() > 0.1
    # Stop-and-go: drivers come to a stop, drive off above 3 m/s, and stop again.
    assert sum(stops_after_going(c) >= 2) > 20
    assert jam_run.summary["still_queued"] > 0 or np.mean(c["v_Vel"]) < 15.0


def test_vehicles_never_overlap_and_stay_on_their_lanes(jam_run):
    c = jam_run.columns
    assert gaps(c).min() > -1e-6
    assert np.all(c["v_Vel"] >= 0) and np.all(np.isfinite(c["Local_Y"]))
    lanes = np.unique(c["Lane_ID"])
    assert set(lanes) <= {1, 2, 3, 4}
    dropped_lane = (c["Lane_ID"] == 3) & (c["Local_Y"] > 1500.0)
    assert not dropped_lane.any(), "no vehicle drives past the end of the dropped lane"
    ramp = c["Lane_ID"] == 4
    assert np.all((c["Local_Y"][ramp] >= 1000.0) & (c["Local_Y"][ramp] <= 1250.0))
    assert jam_run.summary["lane_changes"] > 100


def test_same_seed_same_output_other_seed_differs():
    config = SimConfig(demand=3000.0, minutes=1.0, warmup_minutes=0.5, seed=7)
    a, b = simulate(config), simulate(config)
    assert all(np.array_equal(a.columns[k], b.columns[k]) for k in a.columns)
    c = simulate(config, seed=8)
    assert len(c.columns["Frame_ID"]) != len(a.columns["Frame_ID"]) or not np.array_equal(
        c.columns["Local_Y"], a.columns["Local_Y"]
    )


def test_ovm_runs_free_and_jams():
    free = simulate(SimConfig(road=Road(on_ramp=None), demand=1200.0, minutes=2.0, car_following="ovm"))
    assert np.mean(free.columns["v_Vel"]) > 0.85 * 30.0
    assert stops_after_going(free.columns).sum() == 0
    jam = simulate(SimConfig(minutes=4.0, car_following="ovm", **CONGESTED))
    speed, count = space_time_speed(jam.columns, 50.0, 10.0)
    assert (speed[count > 30] < 1.0).sum() > 20
    assert gaps(jam.columns).min() > -1e-6


def test_ngsim_roundtrip_and_direct_scenes(tmp_path, free_run):
    path = tmp_path / "sim.txt"
    write_ngsim_raw(path, free_run.columns)
    (tracks,) = read_ngsim(path)
    assert len(tracks) == len(free_run.columns["Frame_ID"])
    assert tracks.num_vehicles == free_run.summary["vehicles_recorded"]
    order = np.lexsort((free_run.columns["Frame_ID"], free_run.columns["Vehicle_ID"]))
    assert np.allclose(tracks.y, free_run.columns["Local_Y"][order], atol=1e-3)
    scenes, keys, report = simulation_scenes(free_run, WindowConfig())
    assert report.kept_windows == len(scenes) > 100
    assert all(s.dataset == "sim" for s in scenes[:10])


def test_invalid_configs():
    with pytest.raises(ValueError, match="car_following"):
        SimConfig(car_following="gipps")
    with pytest.raises(ValueError, match="dt must divide"):
        SimConfig(dt=0.03)
    with pytest.raises(ValueError, match="on-ramp must end"):
        Road(length=500.0)
    with pytest.raises(ValueError, match="lane drop needs"):
        Road(lanes=1, on_ramp=None, lane_drop=LaneDrop())


def test_a_mobil_threshold_per_regime_of_each_drivers_spacing():
    from swift_pyg.sim.realism import lane_change_rates, trajectory_quantities

    dense = dict(road=Road(on_ramp=None, lane_drop=LaneDrop(1500.0)), demand=4800.0, minutes=1.0, seed=2)
    rates = {}
    for name, threshold in (("one", 0.1), ("no congested changes", (0.1, 0.1, 50.0))):
        run = simulate(SimConfig(**dense, lane_change_threshold=threshold))
        rates[name] = lane_change_rates(trajectory_quantities(run.columns))
    one, none_congested = rates["one"], rates["no congested changes"]
    assert one["congested"] > 0 and none_congested["congested"] < 0.2 * one["congested"]
    assert none_congested["free"] > 0
    with pytest.raises(ValueError, match="one per regime"):
        SimConfig(lane_change_threshold=(0.1, 0.2))
