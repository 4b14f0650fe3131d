"""swift_pyg.checkpoint: one format, stamped on save; a model loaded without the trainer; another format an error
naming both versions; what a checkpoint holds."""

import pytest
import torch

from swift_pyg.checkpoint import FORMAT_VERSION, inspect_checkpoint, load_model, load_run, read_checkpoint
from swift_pyg.config import load_config
from swift_pyg.train import TrajectoryModule

from .models.test_fixed_weights import fixed_batch

SMALL = {"architecture": {"hidden": 8, "heads": 2, "modes": 2}}


def save(path, module: TrajectoryModule, **extra) -> dict:
    """A checkpoint as Lightning writes it (hyper-parameters, ``model.``-prefixed weights), stamped by the module."""
    state = {"hyper_parameters": dict(module.hparams), "epoch": 3, "global_step": 40,
             "state_dict": {f"model.{k}": v for k, v in module.model.state_dict().items()}}  # fmt: skip
    module.on_save_checkpoint(state)
    state.update(extra)
    torch.save(state, path)
    return state


@pytest.fixture
def module():
    torch.manual_seed(0)
    config = load_config("sim", [f"model.config.architecture.{k}={v}" for k, v in SMALL["architecture"].items()])
    return TrajectoryModule("swift", SMALL, protocol="highway", graph=config["graph"], run_config=config)


def test_a_saved_checkpoint_loads_the_same_model_without_the_trainer(tmp_path, module):
    assert save(tmp_path / "a.ckpt", module)["swift_pyg_format"] == FORMAT_VERSION
    model, hparams = load_model(tmp_path / "a.ckpt")
    batch = fixed_batch()
    with torch.no_grad():
        torch.testing.assert_close(model(batch).trajectory, module.model.eval()(batch).trajectory)
    assert hparams["model"] == "swift" and not model.training


@pytest.mark.reliability("resume and checkpoints", "clear error")
@pytest.mark.parametrize("version", [None, 2, 3, FORMAT_VERSION + 1])
def test_another_format_is_an_error_naming_both_versions(tmp_path, module, version):
    save(tmp_path / "old.ckpt", module, swift_pyg_format=version)
    with pytest.raises(ValueError, match=f"has format {version}; this swift_pyg reads format {FORMAT_VERSION} only"):
        load_model(tmp_path / "old.ckpt")


@pytest.mark.reliability("resume and checkpoints", "clear error")
def test_files_that_are_no_checkpoint_are_named(tmp_path):
    with pytest.raises(FileNotFoundError, match="does not exist"):
        read_checkpoint(tmp_path / "none.ckpt")
    (tmp_path / "junk.ckpt").write_bytes(b"not a pickle")
    with pytest.raises(ValueError, match="junk.ckpt' cannot be read"):
        read_checkpoint(tmp_path / "junk.ckpt")
    torch.save({"weights": 1}, tmp_path / "other.ckpt")
    with pytest.raises(ValueError, match="not a swift-pyg training checkpoint"):
        read_checkpoint(tmp_path / "other.ckpt")


def test_inspect_says_what_a_checkpoint_holds(tmp_path, module):
    save(tmp_path / "a.ckpt", module)
    info = inspect_checkpoint(tmp_path / "a.ckpt")
    assert info["format"] == FORMAT_VERSION and info["model"] == "swift" and info["protocol"] == "highway"
    assert (info["epoch"], info["global_step"]) == (3, 40) and info["data"]["source"] == "sim"
    assert info["weights"] == sum(v.numel() for v in module.model.state_dict().values())


def test_load_run_names_the_model_settings_a_given_configuration_changes(tmp_path, module):
    save(tmp_path / "a.ckpt", module)
    assert load_run(tmp_path / "a.ckpt")[2]["model"]["config"] == module.hparams.run_config["model"]["config"]
    with pytest.raises(ValueError, match=r"differing model.config keys: \[.*'architecture.hidden'"):
        load_run(tmp_path / "a.ckpt", "sim")


class Payload:
    """Pickles as a call that writes a file: what a crafted checkpoint or scene would run."""

    def __init__(self, path):
        self.path = str(path)

    def __reduce__(self):
        return (open, (self.path, "w"))


@pytest.mark.reliability("code in a file", "clear error")
def test_a_crafted_checkpoint_is_refused_before_anything_in_it_runs(tmp_path, module):
    marker = tmp_path / "ran"
    save(tmp_path / "crafted.ckpt", module, callbacks={"x": Payload(marker)})
    with pytest.raises(ValueError, match="crafted.ckpt' cannot be read"):
        load_model(tmp_path / "crafted.ckpt")
    assert not marker.exists()
