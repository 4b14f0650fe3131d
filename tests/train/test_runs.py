import json

import pytest
import yaml

from swift_pyg.train import train
from swift_pyg.train.config import max_time
from swift_pyg.train.runs import cap_raised, fit_run, is_finished, mean_spread, stopped_by

from .conftest import tiny_config
from .test_fit import assert_same_weights, weights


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
    assert fit_run(config(2), run, log=logs.append)[1]["epochs"] == 2
    assert stopped_by(run) == "epoch cap" and is_finished(config(2), run) and is_finished(config(1), run)
    assert cap_raised(config(3), run) and not is_finished(config(3), run)
    (run / "result.json").write_text("{}")  # a benchmark's evaluation of the 2-epoch weights
    assert fit_run(config(3), run, log=logs.append)[1]["epochs"] == 3
    assert not (run / "result.json").exists()
    assert "epoch cap raised" in logs[1] and "resuming" in logs[2]
    train(config(3), tmp_path / "straight")
    assert_same_weights(weights(tmp_path / "straight/checkpoints/last.ckpt"), weights(run / "checkpoints/last.ckpt"))
