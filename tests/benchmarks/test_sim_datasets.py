"""benchmarks/sim_datasets.py --quick: drivers, traffic and predictability of a simulated dataset and of a real one,
and the simulated set's MLPs scored on the real windows, tabulated."""

import json

from .scripts import run_script


def test_quick_run_measures_drivers_traffic_and_predictability(tmp_path):
    out = run_script("sim_datasets.py", "--quick", "--datasets", "accuracy,commonroad", "--transfer",
                     "--history-noise", "3", "--root", tmp_path / "data", "--out", tmp_path / "out")  # fmt: skip
    written = json.loads((tmp_path / "out" / "sim_datasets.json").read_text())
    results = written["results"]
    assert written["history_noise"] == 3.0
    result, real = results["accuracy"], results["commonroad"]
    drivers = result["drivers"]
    assert drivers["model"] == "idm" and drivers["acceleration_noise"] == []  # the uncalibrated population
    assert 0.05 < drivers["coefficient_of_variation"]["T"] < 0.3 and drivers["coefficient_of_variation"]["b"] == 0
    traffic, predictable = result["traffic"], result["predictability"]
    assert abs(sum(traffic[f"{r}_share"] for r in ("free", "synchronized", "congested")) - 1) < 1e-9
    assert traffic["spacing_source_shares"] == {"recorded": 1.0}  # the simulator records every spacing
    cv = predictable["rmse"]["constant_velocity"]
    assert len(cv) == 5 and all(a < b for a, b in zip(cv, cv[1:])), "constant velocity's error grows"
    assert set(predictable["rmse"]) == {"constant_velocity", "mlp_own", "mlp_with_neighbours"}
    assert all(len(v) == 5 for v in predictable["rmse"].values()) and len(predictable["departure_std"]) == 5
    assert predictable["test_targets"] > 0 and (tmp_path / "data" / "accuracy" / "raw").is_dir()
    assert "| RMSE mlp_with_neighbours" in out and "| spread of T (std / mean) |" in out
    assert real["drivers"] is None and real["predictability"]["transfer"] == {}
    there = predictable["transfer"]["commonroad"]  # every CommonRoad window, as the sim-to-real table scores
    assert there["test_targets"] > real["predictability"]["test_targets"]
    assert set(there["rmse"]) == set(predictable["rmse"])
    assert set(there["departure"]) == {"mlp_own", "mlp_with_neighbours"}
    assert all(-1 <= d["correlation"] <= 1 and d["predicted_std"] > 0 for d in there["departure"].values())
    assert "| accuracy | commonroad |" in out
