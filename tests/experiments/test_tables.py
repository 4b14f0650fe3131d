"""The paper's tables as cells: every cell is a valid configuration, the switches are the paper's, cells that
train the same configuration share one run, the published tables are whole."""

import pytest
import yaml

from swift_pyg.config import max_time
from swift_pyg.config.named import CONFIG_DIR, MODELS_DIR
from swift_pyg.config.settings import config_changes
from swift_pyg.experiments import EXPERIMENTS
from swift_pyg.experiments.runner import Plan, describe, relative_changes, select_cells
from swift_pyg.experiments.tables import COMPONENT_ROWS, DEFAULT_LOCATIONS, STRUCTURE_ROWS, Cell
from swift_pyg.models import SWIFTConfig
from swift_pyg.runs import CAPS

#: The real data the sim-to-real and accuracy tables name (a configuration needs no files to be valid).
REAL_LOCATIONS = {
    "us101": ["ngsim", "data.raw=us101"],
    "commonroad": ["data.source=commonroad", "data.raw=commonroad"],
}


@pytest.fixture
def plan(tmp_path):
    return Plan("sim", out=tmp_path, locations={**DEFAULT_LOCATIONS, **REAL_LOCATIONS},
                evaluate_on=("commonroad",))  # fmt: skip


@pytest.mark.parametrize("name", [n for n in EXPERIMENTS if n != "flowadapt"])
def test_every_cell_is_a_valid_configuration(plan, name):
    for _, cell in select_cells(name, plan):
        config = plan.config(cell)
        assert config["trainer"]["max_time"] == max_time(CAPS["max_minutes"])
        assert config["optim"]["schedule"] == "plateau"
        assert config["data"]["root"].startswith(str(plan.out / "data"))


@pytest.mark.parametrize("name", sorted(EXPERIMENTS))
def test_published_rows_fill_their_columns(plan, name):
    for table in EXPERIMENTS[name].published:
        assert table.label.startswith("tab:") and all(len(row) == len(table.columns) for row in table.rows)
    assert all(len(cell.row) == len(EXPERIMENTS[name].columns) for cell in EXPERIMENTS[name].cells(plan))


def test_a_file_location_is_a_dataset_of_its_own(plan):
    """The sitting's data overrides describe the plan's data: a location given by files does not take them."""
    plan.overrides = ["data.options.minutes=2", "model.config.architecture.hidden=16"]
    real = plan.config(Cell((), location="us101"))
    assert real["data"]["source"] == "ngsim" and real["data"]["options"] == {} and real["data"]["raw"] == "us101"
    assert real["model"]["config"]["architecture"]["hidden"] == 16
    assert plan.config(Cell((), location="on_ramp"))["data"]["options"]["minutes"] == 2


def test_a_fine_tuning_cell_starts_from_the_best_checkpoint_of_the_run_it_names(plan):
    tuned = next(c for _, c in select_cells("sim_to_real", plan) if c.row[0] == "swift_finetuned")
    start = plan.run_folder(plan.config(tuned.init_from)) / "checkpoints" / "best.ckpt"
    assert plan.config(tuned)["model"]["init_from"] == str(start)


def swift(config: dict) -> SWIFTConfig:
    """The SWIFT configuration a run configuration builds (every field, the defaults included)."""
    return SWIFTConfig.from_dict(config["model"]["config"])


def test_switches_are_the_papers(plan):
    components = [swift(plan.config(c)).ablations for _, c in select_cells("components", plan)]
    for on, model in zip(COMPONENT_ROWS, components):
        ir, se, de, hd = on
        assert model.pairwise is (not ir) and model.static_encoder is se
        assert model.dynamic_encoder is de and model.hybrid_decoder is hd
    for (fre, swin, percent, rho), (_, cell) in zip(STRUCTURE_ROWS, select_cells("structural_priors", plan)):
        config = plan.config(cell)
        ablations = swift(config).ablations
        assert ablations.flow_regime_encoder is fre and ablations.graph == ("learned" if swin else "radius")
        assert config["data"]["train_fraction"] == percent / 100 and cell.noise == rho
    weights = [plan.config(c)["protocol"]["loss_weights"] for _, c in select_cells("loss_weights", plan)]
    assert weights == [[1.0, 0.1, 0.1], [0.5, 0.5, 0.5], [1.0, 0.5, 0.5]]
    assert [plan.config(c)["graph"]["varphi"] for _, c in select_cells("connection_cost", plan)] == [1, 2, 3]
    fusion = [swift(plan.config(c)).architecture.decoder_fusion for _, c in select_cells("fusion", plan)]
    assert fusion == ["add", "concat", "attention"]


def test_one_run_per_distinct_configuration(plan, tmp_path):
    """Full SWIFT is one run wherever a table holds it: the components' full row, the attention fusion, the
    default loss weights spelled out, varphi = 3, noise-free and full-data rows."""
    full = {
        "components": 4,
        "fusion": 2,
        "loss_weights": 2,
        "connection_cost": 2,
        "robustness": 0,
        "sample_efficiency": 0,
        "structural_priors": 6,
    }
    configs = {name: plan.config(select_cells(name, plan, [i])[0][1]) for name, i in full.items()}
    folders = {name: plan.run_folder(config) for name, config in configs.items()}
    assert len(set(folders.values())) == 1
    trained = tmp_path / "trained"  # the run one of them trained is the run of every other
    trained.mkdir()
    (trained / "config.yaml").write_text(yaml.safe_dump(configs["components"], sort_keys=False))
    assert all(config_changes(config, trained) == [] for config in configs.values())
    noisy = [plan.run_folder(plan.config(c)) for _, c in select_cells("robustness", plan) if c.model is None]
    assert len(set(noisy)) == 1 and len(noisy) == 3  # one model, evaluated at three noise levels
    lstm = plan.run_folder(plan.config(select_cells("robustness", plan, [1])[0][1]))
    assert lstm.name.startswith("lstm-") and lstm != folders["fusion"]
    longer = Plan("sim", out=plan.out, max_minutes=60, max_epochs=100)  # raised caps train it on
    assert longer.run_folder(longer.config(select_cells("components", longer, [4])[0][1])) == folders["components"]
    patient = Plan("sim", out=plan.out, patience=10)  # another stopping rule is another run
    assert patient.run_folder(patient.config(select_cells("components", patient, [4])[0][1])) != folders["components"]


def test_the_run_folder_does_not_depend_on_where_out_lies(tmp_path, monkeypatch):
    """``--out`` spelled relative or absolute, or another clone's folder, names the same runs (``data.root``
    lies under ``--out`` and is not the run)."""
    config, models = CONFIG_DIR / "sim.yaml", MODELS_DIR
    monkeypatch.chdir(tmp_path)
    names = set()
    for out in ("records", tmp_path / "records", tmp_path / "elsewhere" / "records"):
        other = Plan(config, out=out, models_dir=models)
        for _, cell in select_cells("robustness", other, [0, 1]):
            names.add(other.run_folder(other.config(cell)).name)
    assert len(names) == 2  # SWIFT and the LSTM


def test_cross_location_trains_on_one_layout_and_tests_on_the_other(tmp_path):
    plan = Plan("sim", out=tmp_path)
    cells = [c for _, c in select_cells("cross_location", plan)]
    assert {(c.location, c.test_location) for c in cells} == {("on_ramp", "lane_drop"), ("lane_drop", "on_ramp")}
    config = plan.config(cells[0])
    assert config["data"]["options"]["layout"] == "on_ramp" and config["data"]["root"].endswith("on_ramp")
    with pytest.raises(ValueError, match="at least two locations"):
        select_cells("cross_location", Plan("sim", locations={"a": ["data.options.layout=plain"]}))


def test_bad_selections_are_named(plan):
    with pytest.raises(ValueError, match="unknown experiment 'nope'"):
        select_cells("nope", plan)
    with pytest.raises(ValueError, match=r"fusion has cells 0\.\.2, not \[7\]"):
        select_cells("fusion", plan, [7])
    with pytest.raises(FileNotFoundError, match="model file"):
        Plan("sim", models_dir=plan.out).config(select_cells("robustness", plan, [1])[0][1])


def test_the_plan_lists_cells_and_what_is_left(plan):
    lines = describe("flowadapt", plan)
    assert lines[0].startswith("0: default table: ") and lines[0].endswith("(to train)")
    assert "not yet configured" in lines[1]  # the grid's table does not exist before the grid
    assert "(trained)" in describe("robustness", plan, [2])[0]  # constant velocity has nothing to train


def test_relative_changes_pair_rows_by_the_other_columns():
    def result(rho, model, rmse):
        metrics = {"horizons_s": [1.0, 5.0], "rmse": rmse, "min_ade": 1.0, "min_fde": 2.0}
        return {"row": [rho, model], "metrics": metrics}

    results = [result("0", "A", [1.0, 2.0]), result("0", "B", [2.0, 4.0]), result("6", "A", [1.5, 3.0])]
    assert relative_changes(EXPERIMENTS["robustness"], results) == [
        ["6", "A", "+50.0 %", "+50.0 %", "+0.0 %", "+0.0 %"]
    ]
    assert relative_changes(EXPERIMENTS["fusion"], results) == []


def test_the_accuracy_cells_take_the_sittings_data_seed(tmp_path):
    """Every accuracy cell trains on data seed 0 (one split) unless the sitting names another, which then holds for
    every cell (it used to be overridden by the cell's own seed 0): another split is another run."""
    default, other = (Plan("sim", out=tmp_path, overrides=extra) for extra in ([], ["data.seed=1"]))
    cells = {plan: [c for _, c in select_cells("accuracy", plan)] for plan in (default, other)}
    assert {default.config(c)["data"]["seed"] for c in cells[default]} == {0}
    assert {other.config(c)["data"]["seed"] for c in cells[other]} == {1}
    assert {other.config(c)["seed"] for c in cells[other]} == {0, 1, 2}  # the training seeds are the rows' own
    runs = {plan: plan.run_folder(plan.config(cells[plan][5])) for plan in (default, other)}
    assert runs[default] != runs[other]
