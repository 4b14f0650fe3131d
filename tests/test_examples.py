"""The examples run as scripts (in this process, as ``__main__``), each in under a minute: the layers and the
small-world graph on their own, training on NGSIM on the shortest US-101 recording (skipped without
../shared/data), and the plot of a scene with a checkpoint trained here."""

import time

import pytest

from swift_pyg.train import train

from .conftest import tiny_config
from .scripts import REPO, run_as_main

EXAMPLES = REPO / "examples"


def run_example(script: str, *args) -> str:
    start = time.perf_counter()
    out = run_as_main(EXAMPLES / script, *args)
    assert time.perf_counter() - start < 60, f"{script} took {time.perf_counter() - start:.0f} s"
    return out


@pytest.mark.parametrize(
    "script, expected",
    [("interaction_layers.py", "gradient reaches the edge weights: True"), ("small_world_graph.py", "E_op (annealed)")],
)
def test_example_runs(script, expected):
    assert expected in run_example(script)


def test_the_ngsim_example_trains_for_the_minutes_it_is_given(small_us101, tmp_path):
    out = run_example("train_ngsim.py", "--raw", small_us101, "--out", tmp_path / "run", "--root", tmp_path / "data",
                      "--minutes", "0.5", "--epochs", "1", "trainer.limit_train_batches=4",
                      "trainer.limit_val_batches=2", "trainer.progress_bar=false")  # fmt: skip
    assert "test RMSE (m): 1 s" in out
    assert "max_time: 00:00:00:30" in (tmp_path / "run" / "config.yaml").read_text()


def test_the_plot_example_labels_the_checkpoints_horizon(sim_root, tmp_path):
    train(tiny_config(sim_root, extra=["trainer.max_epochs=1"]), tmp_path / "run", quiet=True)
    out = run_example("predict_and_plot.py", "--checkpoint", tmp_path / "run" / "checkpoints" / "last.ckpt",
                      "--out", tmp_path / "scene.png")  # fmt: skip
    assert "at +5 s (" in out and (tmp_path / "scene.png").stat().st_size > 10_000
