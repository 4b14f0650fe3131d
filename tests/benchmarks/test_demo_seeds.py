"""benchmarks/demo_seeds.py --quick end to end: runs the demo per seed, keeps its reports, skips seeds kept under
the same budget and runs again those kept under another."""

import importlib
import json

from .scripts import REPO, run_script


def run(*args) -> str:
    return run_script("demo_seeds.py", *args)


def test_quick_seeds_are_run_kept_tabulated_and_skipped(tmp_path, monkeypatch):
    monkeypatch.syspath_prepend(str(REPO / "benchmarks"))
    args = ("--quick", "--seeds", "3", "--out", str(tmp_path / "records"), "--work", str(tmp_path / "work"))
    first = run(*args)
    out = tmp_path / "records" / "quick"
    kept = out / "demo_seeds" / "seed3"
    assert (kept / "metrics.md").is_file() and json.loads((kept / "minutes.json").read_text())["minutes"] > 0
    (row,) = json.loads((out / "demo_seeds.json").read_text())["rows"]
    metrics = json.loads((kept / "metrics.json").read_text())["models"]
    assert row["seed"] == 3 and row["swift"] == metrics["swift"]["rmse"][-1]
    assert row["swift_ahead"] == (row["swift"] < row["lstm"])
    assert row["lstm_congested"] == metrics["lstm"]["per_regime"]["congested"]["rmse"][-1]
    assert "| 3 |" in first and f"ahead of the LSTM at 5 s in {int(row['swift_ahead'])} of the 1 runs" in first
    # one budget for both models, stated, and what each trained in it, from the demo's own runs
    for model in ("swift", "lstm"):
        trained = json.loads((tmp_path / "work" / "quick" / "seed3" / "runs" / model / "test.json").read_text())
        expected = {"budget_minutes": 0.1, "budget_epochs": 1, "epochs": trained["epochs"],
                    "minutes": trained["minutes"]}  # fmt: skip
        assert row["budgets"][model] == expected
    assert "under the same budget: at most 0.1 min of training or 1 epochs" in first
    again = run(*args)
    assert "seed 3: kept, skipped" in again and (out / "demo_seeds.md").read_text().count("| 3 |") == 1
    # a seed kept under another budget (here: the LSTM's, as before the budgets were one) is not kept: run again
    demo_seeds = importlib.import_module("demo_seeds")
    budget = demo_seeds.allowed(demo_seeds.QUICK)
    assert demo_seeds.kept_under(kept, budget)
    budgets = json.loads((kept / "budgets.json").read_text())
    budgets["lstm"]["budget_minutes"] = 0.05
    (kept / "budgets.json").write_text(json.dumps(budgets))
    assert not demo_seeds.kept_under(kept, budget)
