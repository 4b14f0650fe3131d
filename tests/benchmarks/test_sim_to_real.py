"""benchmarks/sim_to_real.py and benchmarks/realism.py --quick end to end."""

import json
import shutil

import pytest

from .scripts import REPO
from .scripts import run_script as run

SHARED = REPO.parent / "shared" / "data"
needs_data = pytest.mark.skipif(not (SHARED / "commonroad").is_dir(), reason="needs ../shared/data")


@needs_data
def test_sim_to_real_quick_pretrains_fine_tunes_and_scores_every_row_on_the_same_real_windows(
    tmp_path, small_commonroad, small_us101
):
    data = ("--commonroad", small_commonroad, "--raw", small_us101)
    out = run("sim_to_real.py", "--quick", "--rows", "constant_velocity,lstm_real,lstm_finetuned", "--out",
              str(tmp_path), *data)  # fmt: skip
    result = json.loads((tmp_path / "quick" / "sim_to_real.json").read_text())["rows"]
    assert list(result) == ["lstm_sim", "constant_velocity", "lstm_real", "lstm_finetuned"]  # pretraining first
    for where in ("us101_test", "commonroad"):
        assert len({r[where]["n_windows"] for r in result.values()}) == 1  # one set of windows for every row
        assert result["constant_velocity"][where]["departure"]["predicted_std"] == 0.0  # from itself: none
        assert result["lstm_real"][where]["departure"]["predicted_std"] > 0
    config = (tmp_path / "quick" / "sim_to_real" / "lstm_finetuned" / "config.yaml").read_text()
    assert "init_from:" in config and "lstm_sim" in config
    assert "| lstm_finetuned |" in out and "Departure from constant velocity" in out
    assert "finished, skipped" in run("sim_to_real.py", "--quick", "--rows", "lstm_sim", "--out", str(tmp_path), *data)
    # rows evaluated before departures were measured: again where the checkpoints are at hand, else left as they are
    runs = tmp_path / "quick" / "sim_to_real"
    for row in ("lstm_real", "lstm_sim"):
        kept = json.loads((runs / row / "result.json").read_text())
        for where in ("us101_test", "commonroad"):
            del kept[where]["departure"]
        (runs / row / "result.json").write_text(json.dumps(kept))
    shutil.rmtree(runs / "lstm_sim" / "checkpoints")
    out = run("sim_to_real.py", "--quick", "--rows", "lstm_real,lstm_sim", "--out", str(tmp_path), *data)
    assert "lstm_real: finished, evaluated again for its departures" in out and "lstm_sim: finished, skipped" in out
    again = json.loads((runs / "lstm_real" / "result.json").read_text())
    assert again["us101_test"]["departure"] == result["lstm_real"]["us101_test"]["departure"]
    assert "| lstm_sim | - | - | - |" in out


@needs_data
def test_realism_quick_compares_both_simulators_with_the_real_data(tmp_path):
    out = run("realism.py", "--quick", "--out", str(tmp_path))
    result = json.loads((tmp_path / "realism.json").read_text())
    for side in ("simulator", "calibrated"):
        ks = result[side]["ks"]
        assert set(ks) == {"overall", "free", "synchronized", "congested"}
        assert all(0 <= v <= 1 for group in ks.values() for v in group.values() if v == v)
    assert (tmp_path / "realism.png").stat().st_size > 20_000
    assert "speed-density RMS" in out
