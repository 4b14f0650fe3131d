"""Every paper experiment end to end on a little simulated traffic (``swift-pyg experiment NAME --quick``):
trains its cells, evaluates them as they say, writes the table beside the published one, reuses finished runs."""

import json
import shutil
from pathlib import Path

import pytest

from swift_pyg.cli import main
from swift_pyg.experiments.runner import equal_epochs_table

TINY = [
    "data.options.minutes=0.25",
    "data.options.drivers=null",  # the runner is under test, not the drivers: the faster uncalibrated ones
    "data.window.stride_sec=2.0",
    "data.batch_size=8",
    "trainer.limit_train_batches=4",
    "trainer.limit_val_batches=2",
    "trainer.progress_bar=false",
]

#: Cells of each experiment that cover its code paths (all of them would train about twenty models).
CELLS = {
    "robustness": "0,3,5",  # SWIFT clean and at rho 3, constant velocity at rho 3
    "sample_efficiency": "0,1",  # SWIFT on all and on 60 % of the training vehicles
    "cross_location": "0,2",  # SWIFT and constant velocity, on-ramp -> lane drop
    "components": "3",  # without interaction reasoning
    "fusion": "0",
    "structural_priors": "4",  # without FRE and SWIN, noise 3
    "loss_weights": "1",
    "connection_cost": "0",  # varphi = 1: another E_op
    "flowadapt": None,
}


@pytest.fixture(scope="module")
def out(tmp_path_factory):
    return tmp_path_factory.mktemp("experiments")


def experiment(name, out, *extra) -> str:
    cells = ["--cells", CELLS[name]] if CELLS[name] else []
    main(["experiment", name, "--quick", "--out", str(out), *cells, *extra, *TINY])
    return (out / f"{name}.md").read_text()


@pytest.mark.parametrize("name", list(CELLS))
def test_runs_end_to_end(name, out, capsys):
    extra = ["--step", "0.4", "--max-scenes", "6", "--threshold", "0.0"] if name == "flowadapt" else []
    text = experiment(name, out, *extra)
    result = json.loads((out / f"{name}.json").read_text())
    assert result["quick"] and all(label in text for label in result["labels"])
    for cell in result["cells"]:
        assert cell["metrics"]["n_windows"] > 0 and len(cell["metrics"]["rmse"]) == 5
        if not cell["run"].split("/")[-1].startswith("constant_velocity"):
            assert 1 <= cell["epochs"] <= 2 and cell["curve"]
    printed = capsys.readouterr().out
    assert "| epochs | minutes | 1 s |" in printed and "Published (tab:" in printed


def test_noise_changes_the_inputs_not_the_truth(out):
    cells = json.loads((out / "robustness.json").read_text())["cells"]
    clean, noisy = cells[0]["metrics"], cells[1]["metrics"]
    assert cells[0]["run"] == cells[1]["run"]  # one model, two evaluations
    assert clean["n_windows"] == noisy["n_windows"] and clean["rmse"] != noisy["rmse"]
    assert "Change against noise rho = 0." in (out / "robustness.md").read_text()


def test_the_noise_unit_is_a_parameter_with_tables_of_its_own(out, capsys):
    """rho counts --noise-unit metres: another unit reuses the trained run, evaluates again under its own names
    and writes its own table beside the default's."""
    main(["experiment", "robustness", "--quick", "--out", str(out), "--cells", "3", "--noise-unit", "0.01", *TINY])
    assert "training in" not in capsys.readouterr().out
    small = json.loads((out / "robustness-unit0.01.json").read_text())
    default = json.loads((out / "robustness.json").read_text())
    assert small["noise_unit_m"] == 0.01 and default["noise_unit_m"] == 0.1
    assert "units of 0.01 m" in (out / "robustness-unit0.01.md").read_text()
    run = Path(small["cells"][0]["run"])
    assert (run / "eval" / "test-rho3-unit0.01.json").is_file() and (run / "eval" / "test-rho3.json").is_file()
    assert small["cells"][0]["metrics"]["rmse"][0] < default["cells"][1]["metrics"]["rmse"][0]  # less noise


def test_cross_location_evaluates_every_window_of_the_other_layout(out):
    cells = json.loads((out / "cross_location.json").read_text())["cells"]
    assert cells[0]["row"] == ["on_ramp -> lane_drop", "SWIFT"]
    assert cells[0]["metrics"]["n_windows"] == cells[1]["metrics"]["n_windows"]
    assert (out / "data" / "on_ramp").is_dir() and (out / "data" / "lane_drop").is_dir()


def test_flowadapt_writes_its_grid_and_table(out):
    grid = json.loads((out / "flowadapt" / "regime_grid.json").read_text())
    assert grid["values"] == [0.1, 0.5, 0.9] and sum(grid["scenes"].values()) > 0
    table = json.loads((out / "flowadapt" / "regime_table.json").read_text())
    assert len(table["regime_table"]) == 3 and "step 0.4" in table["source"]
    assert (out / "flowadapt" / "regime_grid.png").stat().st_size > 5_000
    cells = json.loads((out / "flowadapt.json").read_text())["cells"]
    assert [c["row"][0] for c in cells] == ["default table", "grid table", "paper's table"]
    assert len({c["run"] for c in cells}) == 3  # three E_op tables, three trainings


def test_flowadapt_runs_the_chosen_cells(out, capsys):
    """``--cells 0``: the grid on the default table's model and its row alone, nothing trained again."""
    grid = (out / "flowadapt" / "regime_grid.json").read_text()
    main(["experiment", "flowadapt", "--quick", "--out", str(out), "--cells", "0",
          "--step", "0.4", "--max-scenes", "6", "--threshold", "0.0", *TINY])  # fmt: skip
    cells = json.loads((out / "flowadapt.json").read_text())["cells"]
    assert [c["row"][0] for c in cells] == ["default table"]
    assert (out / "flowadapt" / "regime_grid.json").read_text() == grid  # the same grid settings: kept
    assert "training in" not in capsys.readouterr().out


def test_finished_cells_are_reused(out, capsys):
    experiment("fusion", out)
    printed = capsys.readouterr().out
    assert "training in" not in printed and "| Add |" in printed


def test_kept_results_rebuild_a_table_without_checkpoints(out, tmp_path, capsys):
    """Checkpoints stay out of git: a clone holding a finished cell's config, test.json and evaluations (and no
    weights) writes the table again without training or loading anything."""
    experiment("fusion", out)
    clone = tmp_path / "clone"  # what git keeps of the runs: all but their checkpoints
    shutil.copytree(out / "runs", clone / "runs", ignore=shutil.ignore_patterns("checkpoints"))
    capsys.readouterr()
    assert experiment("fusion", clone) == (out / "fusion.md").read_text()
    assert "training in" not in capsys.readouterr().out and not list(clone.rglob("*.ckpt"))


def test_cells_stopped_at_different_epochs_are_compared_at_the_epochs_all_reached():
    def cell(row, val):
        curve = [{"epoch": e + 1, "minutes": 2.0 * (e + 1), "val_rmse_5s": v, "val_loss": v} for e, v in enumerate(val)]
        return {"row": [row], "run": row.split()[0], "curve": curve}

    cells = [cell("cheap", [5.0, 4.0, 3.5, 3.0]), cell("full", [5.5, 4.5]), cell("full noisy", [5.5, 4.5])]
    cells.append({"row": ["constant velocity"], "run": "cv", "curve": []})
    text = equal_epochs_table(["model"], cells)
    assert "after 2 epochs" in text and "| cheap | 4.0 | 4.00 |" in text and "| full | 4.0 | 4.50 |" in text
    assert "constant velocity" not in text and "noisy" not in text  # trained runs only, each once
    assert equal_epochs_table(["model"], cells[1:]) is None  # one trained cell
    assert equal_epochs_table(["model"], [cells[1], cell("same", [5.0, 4.0])]) is None  # the same epochs
