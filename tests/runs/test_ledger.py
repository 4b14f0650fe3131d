import json
import shutil

import pytest
import yaml

from swift_pyg.config import max_time
from swift_pyg.config.settings import config_changes
from swift_pyg.runs.folders import cap_raised, mean_spread, stopped_by
from swift_pyg.runs.ledger import fit_run, is_finished
from swift_pyg.train import train

from ..conftest import tiny_config
from ..train.test_fit import assert_same_weights, weights


def _run(folder, epochs, minutes, max_epochs=60, cap_minutes=30.0):
    folder.mkdir()
    trainer = {"max_epochs": max_epochs, "max_time": max_time(cap_minutes), "patience": 6}
    (folder / "config.yaml").write_text(yaml.safe_dump({"trainer": trainer}))
    (folder / "test.json").write_text(json.dumps({"epochs": epochs, "minutes": minutes}))
    return folder


@pytest.mark.parametrize(
    "epochs, minutes, reason",
    [(60, 12.0, "epoch cap"), (23, 30.2, "wall-clock cap"), (22, 7.4, "early stopping")],
)
def test_stopped_by_tells_which_cap_ended_a_run(tmp_path, epochs, minutes, reason):
    assert stopped_by(_run(tmp_path / "run", epochs, minutes)) == reason


def test_stopped_by_a_run_that_did_not_train(tmp_path):
    assert stopped_by(tmp_path) == "-"


def test_mean_spread_is_the_mean_and_half_the_range():
    assert mean_spread([2.33, 2.39]) == pytest.approx((2.36, 0.03))


def test_a_raised_cap_trains_a_finished_run_on_to_the_weights_of_one_run(sim_root, tmp_path):
    """A run stopped at its epoch cap is finished under that cap; under a higher one it trains on from its last
    checkpoint, and ends with the weights of a run that had the higher cap from the start."""
    config = lambda epochs: tiny_config(sim_root, extra=[f"trainer.max_epochs={epochs}", "optim.schedule=plateau"])  # noqa: E731
    run, logs = tmp_path / "run", []
    assert fit_run(config(2), run, log=logs.append)[0]["epochs"] == 2
    assert stopped_by(run) == "epoch cap" and is_finished(config(2), run) and is_finished(config(1), run)
    assert cap_raised(config(3), run) and not is_finished(config(3), run)
    (run / "result.json").write_text("{}")  # a benchmark's evaluation of the 2-epoch weights
    assert fit_run(config(3), run, log=logs.append)[0]["epochs"] == 3
    assert not (run / "result.json").exists()
    assert "epoch cap raised" in logs[1] and "resuming" in logs[2]
    train(config(3), tmp_path / "straight")
    assert_same_weights(weights(tmp_path / "straight/checkpoints/last.ckpt"), weights(run / "checkpoints/last.ckpt"))


def test_a_folder_of_a_run_under_other_settings_is_not_that_run(tmp_path):
    """Caps, the data's cache folder and its loading are not the run; every other setting is, including one the
    stored run lacks (a setting added, or a default named, since it was trained)."""
    config = {"data": {"root": "a", "seed": 0}, "model": {"name": "swift", "config": {"hidden": 64}},
              "trainer": {"max_epochs": 60, "max_time": max_time(30.0), "patience": 6}}  # fmt: skip
    run = tmp_path / "run"
    run.mkdir()
    (run / "config.yaml").write_text(yaml.safe_dump(config))
    assert config_changes(config, tmp_path / "elsewhere") == []  # no run there yet
    moved = {**config, "data": {"root": "b", "seed": 0}, "trainer": {**config["trainer"], "max_epochs": 90}}
    assert config_changes(moved, run) == []
    other = {**config, "model": {"name": "swift", "config": {"hidden": 64, "interaction_loss_on": "e_le"}}}
    assert config_changes(other, run) == ["model.config.interaction_loss_on"]
    (run / "test.json").write_text(json.dumps({"epochs": 3, "minutes": 1.0}))
    assert is_finished(moved, run)
    with pytest.raises(ValueError, match=r"run/config.yaml holds a run of other settings \(model.config.interaction"):
        is_finished(other, run)


def test_a_run_folder_moved_with_its_data_is_the_same_run(tmp_path, monkeypatch):
    """Paths (the raw data, the checkpoint a run starts from) are compared as seen from the run folder: a clone
    of the repository with its data beside it holds the same runs, other data makes another run."""

    def config(root):
        return {"data": {"raw": str(root / "shared/us101"), "seed": 0},
                "model": {"name": "lstm", "init_from": str(root / "repo/runs/pre/checkpoints/best.ckpt")},
                "trainer": {"max_epochs": 60, "max_time": max_time(30.0), "patience": 6}}  # fmt: skip

    run = tmp_path / "a/repo/runs/fine"
    run.mkdir(parents=True)
    (run / "config.yaml").write_text(yaml.safe_dump(config(tmp_path / "a")))
    (run / "test.json").write_text(json.dumps({"epochs": 3, "minutes": 1.0, "checkpoint": str(run / "x/last.ckpt")}))
    clone = tmp_path / "b/repo/runs/fine"
    shutil.copytree(run, clone)
    assert config_changes(config(tmp_path / "a"), run) == []
    assert config_changes(config(tmp_path / "b"), clone) == []
    assert is_finished(config(tmp_path / "b"), clone)
    other = config(tmp_path / "b")
    other["data"]["raw"] = str(tmp_path / "b/shared/highd")
    assert config_changes(other, clone) == ["data.raw"]
    relative = {**config(tmp_path / "b"), "model": {"name": "lstm", "init_from": "runs/pre/checkpoints/best.ckpt"}}
    monkeypatch.chdir(tmp_path / "b/repo")  # as given on the command line, from the repository
    assert config_changes(relative, clone) == []
