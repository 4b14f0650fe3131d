"""benchmarks/accuracy.py --quick end to end: trains, evaluates, skips finished runs, writes the table."""

import json

import pytest

from .scripts import REPO, run_script


def run(*args) -> str:
    return run_script("accuracy.py", *args)


@pytest.mark.skipif(not (REPO.parent / "shared" / "data" / "commonroad").is_dir(), reason="needs ../shared/data")
def test_quick_run_trains_evaluates_resumes_and_tabulates(tmp_path, small_commonroad):
    models = "constant_velocity,mlp_neighbours,swift"
    quick = ("--quick", "--commonroad", small_commonroad, "--out", str(tmp_path))
    first = run(*quick, "--models", models, "--seeds", "0")
    out = tmp_path / "quick"
    result = json.loads((out / "accuracy_sim.json").read_text())
    assert set(result["table"]) == set(models.split(","))
    for model in models.split(","):
        run_result = json.loads((out / "accuracy" / "sim" / model / "seed0" / "result.json").read_text())
        assert len(run_result["test"]["rmse"]) == 5 and run_result["test"]["n_windows"] > 0
        assert run_result["commonroad"]["n_windows"] > 0 and "per_regime" in run_result["test"]
        if model != "constant_velocity":  # trained under the caps, with its learning curve
            assert 1 <= run_result["epochs"] <= 2 and len(run_result["curve"]) == run_result["epochs"]
            assert all(c["minutes"] > 0 and c["val_rmse_5s"] > 0 for c in run_result["curve"])
        assert ("graph" in run_result["test"]) == (model == "swift")  # SWIFT's interaction graph against E_op
    assert "| swift | 1 |" in first and "swift / constant_velocity at 5 s" in first
    assert "| min/epoch |" in first and "Best validation RMSE at 5 s within" in first  # pace, and equal epochs
    assert result["at_equal_epochs"]["seeds"] == {"swift": 1}
    assert "| model | seeds | edges_per_agent | e_op_edges_per_agent | precision | recall |" in first
    assert (out / "accuracy_sim.md").is_file() and (out / "accuracy_sim.png").stat().st_size > 10_000
    again = run(*quick, "--models", "swift", "--seeds", "0")
    assert "swift seed 0: finished, skipped" in again
    reevaluated = run(*quick, "--models", "mlp_neighbours", "--seeds", "0", "--reevaluate")
    assert "finished, skipped" not in reevaluated and "seed 0: training" not in reevaluated  # evaluated only
    table_only = run(*quick, "--table-only")
    assert "| mlp_neighbours | 1 |" in table_only
    # a run trained under other settings (here: as if before a default changed) is left out, and named
    stored = out / "accuracy" / "sim" / "swift" / "seed0" / "config.yaml"
    stored.write_text(stored.read_text().replace("interaction_loss_on: e_le", "interaction_loss_on: probability"))
    stale = run(*quick, "--table-only")
    assert "| swift | 1 |" not in stale and "| mlp_neighbours | 1 |" in stale
    assert "trained under other settings" in stale and "(model.config.interaction_loss_on)" in stale


def test_unknown_models_are_an_error(tmp_path):
    error = run_script("accuracy.py", "--quick", "--models", "transformer", "--out", str(tmp_path), code=2)
    assert "unknown models ['transformer']" in error
