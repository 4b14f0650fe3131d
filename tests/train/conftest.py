"""A tiny simulated dataset and configuration shared by the training tests (built once per session)."""

import pytest

from swift_pyg.train import load_config
from swift_pyg.train.datasets import dataset_from_config


def tiny_overrides(root, model: str = "swift") -> list[str]:
    hidden = ["model.config.hidden=8", "model.config.heads=2", "model.config.modes=2"] if model == "swift" else []
    return [
        f"data.root={root}",
        "data.options.minutes=0.25",
        "data.window.stride_sec=2.0",
        "data.batch_size=8",
        "trainer.limit_train_batches=6",
        "trainer.limit_val_batches=2",
        "trainer.progress_bar=false",
        "trainer.max_epochs=3",
        "trainer.patience=100",
        *hidden,
    ]


def tiny_config(root, model: str = "swift", extra=()) -> dict:
    config = load_config(None, [*tiny_overrides(root, model), *extra])
    if model != "swift":
        config["model"] = {"name": model, "config": {"hidden": 8} if model == "lstm" else {}}
    return config


@pytest.fixture(scope="session")
def sim_root(tmp_path_factory):
    root = tmp_path_factory.mktemp("sim")
    for split in ("train", "val", "test"):
        dataset_from_config(tiny_config(root), split, log=False)
    return root
