import numpy as np
import pytest

from swift_pyg.cli import main
from swift_pyg.data import write_ngsim_raw
from swift_pyg.data.calibration import THRESHOLDS, calibrate, commonroad_columns
from swift_pyg.data.commonroad_io import read_commonroad
from swift_pyg.sim import SimConfig, simulate
from swift_pyg.sim.calibration import load_driver_calibration
from tests.conftest import SHARED_DATA, require


def test_commonroad_leaders_are_the_vehicles_ahead_in_the_lane():
    path = sorted(require(SHARED_DATA / "commonroad" / "US101").glob("*.xml"))[0]
    tracks = read_commonroad(path)
    c = commonroad_columns(tracks)
    lead = c["Preceding"] > 0
    assert lead.mean() > 0.5
    key = {(v, f): i for i, (v, f) in enumerate(zip(c["Vehicle_ID"], c["Frame_ID"]))}
    rows = np.flatnonzero(lead)
    leader = np.array([key[(p, f)] for p, f in zip(c["Preceding"][rows], c["Frame_ID"][rows])])
    np.testing.assert_allclose(c["Space_Headway"][rows], c["Local_Y"][leader] - c["Local_Y"][rows], atol=2.0)
    assert (c["Space_Headway"][rows] > 0).all()
    order = np.lexsort((c["Frame_ID"], c["Vehicle_ID"]))
    vehicle, lane = c["Vehicle_ID"][order], c["Lane_ID"][order]
    steps = (vehicle[1:] == vehicle[:-1]) & (lane[1:] != lane[:-1])  # onto the next lanelet, or a lane change
    assert steps.sum() <= 3 * len(np.unique(vehicle))
    np.testing.assert_allclose(c["v_Vel"], np.hypot(tracks.vx, tracks.vy))


@pytest.fixture(scope="module")
def sim_file(tmp_path_factory):
    path = tmp_path_factory.mktemp("raw") / "sim.txt"
    write_ngsim_raw(path, simulate(SimConfig(demand=3500.0, minutes=1.5, seed=2)).columns)
    return path


def test_cli_calibrate_then_simulate_with_it(sim_file, tmp_path, capsys):
    out = tmp_path / "cal.json"
    main(["calibrate", "--ngsim", str(sim_file.parent), "--minutes", "0.2", "--out", str(out)])
    assert "MOBIL threshold" in capsys.readouterr().out
    calibration = load_driver_calibration(out)
    assert calibration.source["command"].startswith(f"swift-pyg calibrate --ngsim {sim_file.parent}")
    fit = calibration.source["fit"]
    assert calibration.model == "idm" and fit["vehicles"] == len(calibration.fits["idm"]["samples"]) > 50
    assert min(THRESHOLDS) <= calibration.lane_change_threshold <= max(THRESHOLDS)
    assert calibration.source["files"][0]["file"] == "sim.txt" and len(calibration.source["files"][0]["md5"]) == 32
    median = {k: v[1] for k, v in fit["percentiles_10_50_90"].items()}  # the uncalibrated drivers' centres
    assert median["T"] == pytest.approx(1.4, rel=0.1) and median["v0"] == pytest.approx(30.0, rel=0.1)
    residuals = calibration.source["residuals"]  # recorded, and the drivers stay noise-free without --noise
    assert residuals["ornstein_uhlenbeck"]["window"] == 11 and len(residuals["autocorrelation"]) == 22
    assert residuals["ornstein_uhlenbeck"]["rows"] > 1000 and calibration.acceleration_noise == {}
    with pytest.raises(ValueError, match="NGSIM"):
        calibrate([], progress=False)
    main(["simulate", "--demand", "1500", "--minutes", "0.3", "--drivers", str(out), "--out", str(tmp_path)])
    assert (tmp_path / "sim-demand1500-seed0.txt").is_file()
    with pytest.raises(SystemExit, match="not 'ovm'"):
        main(
            [
                "simulate",
                "--minutes",
                "0.3",
                "--drivers",
                str(out),
                "--car-following",
                "ovm",
                "--out",
                str(tmp_path),
            ]
        )
