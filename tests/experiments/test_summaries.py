"""The accuracy and sim-to-real tables on the one harness (``swift-pyg experiment accuracy / sim_to_real --quick``):
their cells, shared runs, evaluations on other locations and their summaries."""

import json

import pytest

from swift_pyg.cli import main
from swift_pyg.experiments.summaries import against_swift, sim_to_real_summary, summarise

from .test_runner import TINY


def experiment(name, out, *extra) -> tuple[str, dict]:
    main(["experiment", name, "--quick", "--out", str(out), *extra, *TINY])
    return (out / f"{name}.md").read_text(), json.loads((out / f"{name}.json").read_text())


def test_accuracy_trains_each_row_once_evaluates_it_on_every_set_and_summarises(tmp_path, small_commonroad, capsys):
    location = ["--location", "cr=data.source=commonroad", "--location", f"cr=data.raw={small_commonroad}"]
    # constant velocity, MLP with neighbours, SWIFT seed 0: each on the test split and on every CommonRoad window
    cells = ["--cells", "0,1,8,9,10,11", "--evaluate-on", "cr", *location]
    text, result = experiment("accuracy", tmp_path, *cells)
    rows = [tuple(c["row"]) for c in result["cells"]]
    assert rows == [
        (m, "0", where) for m in ("constant_velocity", "mlp_neighbours", "swift") for where in ("test", "cr")
    ]
    runs = [c["run"] for c in result["cells"]]
    assert runs[0::2] == runs[1::2]  # one run per row, evaluated on both sets
    for cell in result["cells"]:
        assert cell["metrics"]["n_windows"] > 0
    test_windows = {c["metrics"]["n_windows"] for c in result["cells"] if c["row"][2] == "test"}
    cr_windows = {c["metrics"]["n_windows"] for c in result["cells"] if c["row"][2] == "cr"}
    assert len(test_windows) == len(cr_windows) == 1 and test_windows != cr_windows  # the same windows per set
    table = result["summary"]["table"]
    assert set(table) == {"constant_velocity", "mlp_neighbours", "swift"} and set(table["swift"]) >= {"test", "cr"}
    assert "graph" in table["swift"]["test"]["overall"] and "graph" not in table["mlp_neighbours"]["test"]["overall"]
    assert "| swift | 1 |" in text and "swift / constant_velocity at 5 s" in text
    assert "Every window of location 'cr'" in text and "| min/epoch |" in text
    assert (tmp_path / "accuracy.png").stat().st_size > 10_000
    capsys.readouterr()
    experiment("accuracy", tmp_path, *cells)  # a second sitting: every run finished, nothing trains
    assert ": training in " not in capsys.readouterr().out


def test_against_swift_says_better_beyond_the_spread_where_it_is():
    def entry(rmse_5s, spread=0.0, seeds=("0", "1")):
        return {"seed": list(seeds), "test": {"overall": {"rmse": [(rmse_5s, spread)], "horizons_s": [5.0]}}}

    table = {"swift": entry(2.07, 0.09), "swift_without_swin": entry(1.94), "swift_pairwise": entry(2.30),
             "swift_one_mode": entry(2.10)}  # fmt: skip
    verdicts = {m: v["against_spread"] for m, v in against_swift(table).items()}
    assert verdicts == {"swift_without_swin": "better", "swift_pairwise": "worse", "swift_one_mode": "equal"}
    table["swift"] = entry(2.07, seeds=("1",))  # one SWIFT seed: no spread, so no verdict either way
    assert {v["against_spread"] for v in against_swift(table).values()} == {"one seed"}


def test_summarise_keeps_the_regimes_every_seed_has():
    def metrics(regimes):
        group = {"n_windows": 3, "rmse": [1.0], "horizons_s": [5.0], "min_ade": 1.0, "min_fde": 2.0}
        return {**group, "per_regime": {r: group for r in regimes}}

    seeds = ((0, ("free", "congested")), (1, ("free",)))
    runs = {"lstm": [{"seed": s, "epochs": 1, "minutes": 1.0, "stopped_by": "-", "curve": [],
                      "sets": {"test": metrics(regimes)}} for s, regimes in seeds]}  # fmt: skip
    assert set(summarise(runs)["lstm"]["test"]) == {"overall", "free"}


def test_sim_to_real_pretrains_fine_tunes_and_scores_every_row_on_the_same_real_windows(
    tmp_path, small_commonroad, small_us101
):
    locations = [
        "--location", "us101=ngsim", "--location", f"us101=data.raw={small_us101}",
        "--location", "us101=data.window.stride_sec=4.0",
        "--location", "commonroad=data.source=commonroad", "--location", f"commonroad=data.raw={small_commonroad}",
    ]  # fmt: skip
    # constant velocity and the LSTM fine-tuned, on both sets: the pretraining on the simulator runs first
    text, result = experiment("sim_to_real", tmp_path, "--cells", "0,1,6,7", *locations)
    assert [tuple(c["row"]) for c in result["cells"]] == [
        (row, seed, where)
        for row, seed in (("constant_velocity", "-"), ("lstm_finetuned", "0"))
        for where in ("us101_test", "commonroad")
    ]
    for where in ("us101_test", "commonroad"):
        scored = [c["metrics"] for c in result["cells"] if c["row"][2] == where]
        assert len({m["n_windows"] for m in scored}) == 1  # one set of windows for every row
        assert scored[0]["departure"]["predicted_std"] == 0.0 and scored[1]["departure"]["predicted_std"] > 0
    tuned = next(c for c in result["cells"] if c["row"][0] == "lstm_finetuned")
    config = (tmp_path / "runs" / tuned["run"].split("/")[-1] / "config.yaml").read_text()
    assert "init_from:" in config and "best.ckpt" in config
    assert "Departure from constant velocity" in text and "| lstm_finetuned | 0 | commonroad |" in text
    assert f"; locations: us101 = ngsim data.raw={small_us101} data.window.stride_sec=4.0; commonroad = " in text
    summary = result["summary"]
    assert {row: list(s) for row, s in summary["seeds"].items()} == {
        "constant_velocity": ["-"],
        "lstm_finetuned": ["0"],
    }
    assert summary["seeds"]["lstm_finetuned"]["0"]["epochs"] == tuned["epochs"] > 0
    cell = next(c["metrics"] for c in result["cells"] if c["row"][0] == "lstm_finetuned")
    assert summary["table"]["lstm_finetuned"]["us101_test"]["rmse"][-1] == [cell["rmse"][-1], 0.0]


def test_the_sim_to_real_summary_averages_each_row_over_its_seeds():
    def cell(row, seed, rmse_5s, predicted):
        departure = {"predicted_std": predicted, "real_std": 7.6, "correlation": 0.2}
        metrics = {"n_windows": 4, "rmse": [rmse_5s], "horizons_s": [5.0], "min_ade": 1.0, "min_fde": 2.0,
                   "departure": departure}  # fmt: skip
        return {"row": [row, seed, "us101_test"], "epochs": 3, "minutes": 1.5, "run": "not-a-run", "metrics": metrics}

    results = [cell("constant_velocity", "-", 8.0, 0.0), cell("swift_sim", "0", 10.0, 9.0),
               cell("swift_sim", "1", 9.0, 8.0)]  # fmt: skip
    parts, extra = sim_to_real_summary(results, plan=None)
    assert extra["table"]["swift_sim"]["us101_test"]["rmse"] == [(9.5, 0.5)]
    assert extra["table"]["swift_sim"]["us101_test"]["departure"]["predicted_std"] == (8.5, 0.5)
    assert extra["goals"] == [
        "- sim-trained SWIFT / constant velocity at 5 s on us101_test: 1.188 (2 seed(s); goal <= 1)"
    ]
    text = "\n".join(parts)
    assert "| swift_sim | 2 | 9.50 ± 0.50 |" in text and "| swift_sim | 0, 1 | 3, 3 | 1.5, 1.5 | -, - |" in text


def test_sim_to_real_names_the_locations_it_needs(tmp_path):
    with pytest.raises(SystemExit, match="sim_to_real needs the locations"):
        experiment("sim_to_real", tmp_path, "--plan")
