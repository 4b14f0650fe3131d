import json

import pytest
import yaml

from swift_pyg.train.config import max_time
from swift_pyg.train.runs import mean_spread, stopped_by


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
