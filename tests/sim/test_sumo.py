"""SUMO as a data source; runs where the extra ``sumo`` (eclipse-sumo) is installed, as in CI."""

import numpy as np
import pytest

from swift_pyg.sim.sumo import SumoConfig, run_sumo, sumo_binary


def sumo_installed() -> bool:
    try:
        sumo_binary("sumo")
        sumo_binary("netconvert")
        return True
    except FileNotFoundError:
        return False


pytestmark = pytest.mark.skipif(
    not sumo_installed(), reason="SUMO is not installed here (pip install 'swift_pyg[sumo]'); CI installs it"
)


def test_a_highway_with_ramp_and_lane_drop_in_ngsim_columns(tmp_path):
    config = SumoConfig(minutes=1.0, warmup_minutes=0.5, demand=4000, ramp_demand=800, lane_drop=1500, seed=3)
    result = run_sumo(config, tmp_path)
    c = result.columns
    assert {"net.net.xml", "demand.rou.xml", "fcd.csv"} <= {p.name for p in tmp_path.iterdir()}
    assert result.summary["vehicles_recorded"] > 50 and c["Frame_ID"].min() == 1
    assert set(np.unique(c["Lane_ID"])) == {1, 2, 3, 4}  # 3 lanes and the ramp
    main = c["Lane_ID"] <= 3
    assert 0 < c["Local_X"][main].min() and c["Local_X"][main].max() < 3 * 3.3 and c["Local_Y"].max() <= 2000
    # after the drop, nobody drives in lane 1 (the lane that ends)
    assert not ((c["Local_Y"] > 1520) & (c["Lane_ID"] == 1)).any()
    again = run_sumo(config)
    assert np.array_equal(again.columns["Local_Y"], c["Local_Y"])  # seeded, deterministic


def test_sumo_traffic_through_the_dataset_pipeline(tmp_path):
    from swift_pyg.data import SimulatedTraffic

    scenarios = {"queue": SumoConfig(minutes=1.0, warmup_minutes=0.5, demand=3000, seed=1)}
    ds = SimulatedTraffic(str(tmp_path), "test", scenarios=scenarios, log=False)
    assert len(ds) > 10 and ds.report["vehicles"] > 20
    assert ds[0].x.shape[1:] == (16, 4)
