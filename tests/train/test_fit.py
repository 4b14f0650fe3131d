"""Training runs: determinism, resume after a kill, DDP on two CPU processes."""

import json
import os
import shutil
import subprocess
import sys
import time

import pytest
import torch

from swift_pyg.checkpoint import load_model
from swift_pyg.config import ConfigError, load_config
from swift_pyg.train import train

from ..conftest import tiny_config, tiny_overrides


def weights(checkpoint):
    return load_model(checkpoint)[0].state_dict()


def assert_same_weights(a, b, atol=0.0):
    assert a.keys() == b.keys()
    for key in a:
        assert torch.allclose(a[key], b[key], atol=atol, rtol=0), key


def cli(*args, **popen):
    env = {**os.environ, "PYTHONWARNINGS": "ignore"}
    return subprocess.Popen([sys.executable, "-m", "swift_pyg.cli", *args], env=env, **popen)


@pytest.mark.reliability("resume and checkpoints", "handled")
def test_resume_after_a_kill_ends_with_the_weights_of_an_uninterrupted_run(sim_root, tmp_path):
    config = tiny_config(sim_root)
    first = train(config, tmp_path / "a")
    assert first["epochs"] == 3 and (tmp_path / "a" / "test.json").is_file()
    with pytest.raises(FileExistsError, match="--resume"):
        train(config, tmp_path / "a")
    changed = tiny_config(sim_root, extra=["optim.lr=0.01", "seed=3", "model.config.architecture.hidden=16"])
    with pytest.raises(ConfigError, match=r"other settings than these: model.config.architecture.hidden, "
                       r"optim.lr, seed \(only the caps"):  # fmt: skip
        train(changed, tmp_path / "a", resume=True)
    more = tiny_config(sim_root, extra=["trainer.max_epochs=3", "trainer.max_time=00:01:00:00"])
    train(more, tmp_path / "a", resume=True)  # the caps may change: nothing to train on after 3 epochs of 3
    broken = tmp_path / "broken"
    (broken / "checkpoints").mkdir(parents=True)
    shutil.copy(tmp_path / "a" / "config.yaml", broken / "config.yaml")
    (broken / "checkpoints" / "last.ckpt").write_bytes(b"truncated")
    with pytest.raises(ValueError, match="last.ckpt' cannot be read"):
        train(config, broken, resume=True)

    # The same run in a subprocess, killed (SIGKILL) as soon as its first epoch-end checkpoint exists.
    killed = tmp_path / "killed"
    process = cli(
        "train", "--out", str(killed), *tiny_overrides(sim_root), stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL
    )
    last = killed / "checkpoints" / "last.ckpt"
    while not last.exists() and process.poll() is None:
        time.sleep(0.02)
    time.sleep(0.2)
    assert process.poll() is None, "the run ended before it could be killed"
    process.kill()
    process.wait()
    assert torch.load(last, weights_only=False)["epoch"] < 2 and not (killed / "test.json").exists()
    train(config, killed, resume=True)  # same seed, and resumed: the weights of the uninterrupted run
    assert_same_weights(weights(tmp_path / "a/checkpoints/last.ckpt"), weights(last))


def test_two_process_ddp_equals_one_process_with_the_same_global_batch(sim_root, tmp_path):
    overrides = [
        *tiny_overrides(sim_root, "lstm"),
        "model.name=lstm",
        "model.config.hidden=8",
        "trainer.max_epochs=2",
        "data.batch_size=8",
        # one scored agent per scene: each rank's mean loss then weighs as much as in one process (with several
        # per scene, ranks scoring different numbers of agents are averaged as equals, as DDP does)
        "data.window.scenes=per_target",
    ]
    # model.config keys of SWIFT do not apply to the LSTM: build its section from scratch
    overrides = [o for o in overrides if not o.startswith("model.config.") or o == "model.config.hidden=8"]
    single = tmp_path / "single"
    train(load_config(None, overrides), single)  # one process: this one
    ddp = tmp_path / "ddp"
    assert cli("train", "--out", str(ddp), "--devices", "2", *overrides, stdout=subprocess.DEVNULL).wait() == 0
    assert_same_weights(weights(single / "checkpoints/last.ckpt"), weights(ddp / "checkpoints/last.ckpt"), atol=1e-5)
    # Test metrics reduced over the two ranks equal one process's on the same weights.
    ddp_test = json.loads((ddp / "test.json").read_text())["test"]
    model, _ = load_model(ddp / "checkpoints/last.ckpt")
    from swift_pyg.config import dataset_from_config
    from swift_pyg.train import evaluate

    config = tiny_config(sim_root, "lstm", extra=["data.window.scenes=per_target"])
    result = evaluate(model, dataset_from_config(config, "test", log=False))
    assert result["n_windows"] > 8
    for i, h in enumerate((1, 2, 3, 4, 5)):
        assert ddp_test[f"test_rmse_{h}s"] == pytest.approx(result["rmse"][i], rel=1e-4)
    assert ddp_test["test_min_ade"] == pytest.approx(result["min_ade"], rel=1e-4)


def test_mixed_precision_training(sim_root, tmp_path):
    result = train(
        tiny_config(sim_root, extra=["trainer.precision=bf16-mixed", "trainer.max_epochs=1"]), tmp_path / "bf16"
    )
    assert result["epochs"] == 1
    assert all(torch.isfinite(torch.as_tensor(v)).all() for v in result["test"].values())
    state = weights(tmp_path / "bf16" / "checkpoints" / "last.ckpt")
    assert all(t.dtype == torch.float32 for t in state.values() if t.is_floating_point())


def test_online_e_op_trains_end_to_end(sim_root, tmp_path):
    """The paper's pipeline (E_op before training) is the default; the online path, the encoder's alpha, beta into
    the annealer at every step, trains from a configuration too, with the run's graph spec."""
    config = tiny_config(sim_root, extra=["model.config.loss.e_op=online", "graph.schedule.iterations=30",
                                          "trainer.max_epochs=1"])  # fmt: skip
    result = train(config, tmp_path / "online")
    assert result["epochs"] == 1 and all(torch.isfinite(torch.as_tensor(v)).all() for v in result["test"].values())
    metrics = (tmp_path / "online" / "logs" / "version_0" / "metrics.csv").read_text()
    assert "train_interaction" in metrics
    # each loss term's gradient on gamma, logged once an epoch (GammaGradients)
    header, *rows = metrics.splitlines()
    columns = header.split(",")
    for term in ("trajectory", "regime", "interaction"):
        values = [row.split(",")[columns.index(f"gamma_grad_{term}")] for row in rows]
        assert any(v and float(v) >= 0 for v in values), term
    model, hparams = load_model(tmp_path / "online" / "checkpoints" / "last.ckpt")
    assert model.config.loss.e_op == "online" and model.graph.schedule.iterations == 30


def test_init_from_starts_a_run_with_a_checkpoints_weights(sim_root, tmp_path):
    from swift_pyg.checkpoint import best_checkpoint
    from swift_pyg.train.fit import build_module

    train(tiny_config(sim_root, extra=["trainer.max_epochs=1"]), tmp_path / "pre", quiet=True)
    start = best_checkpoint(tmp_path / "pre")
    module = build_module(tiny_config(sim_root, extra=[f"model.init_from={start}"]))
    assert_same_weights(module.model.state_dict(), weights(start))
    fresh = build_module(tiny_config(sim_root))
    assert any(not torch.equal(a, b) for a, b in zip(fresh.model.state_dict().values(), weights(start).values()))
    with pytest.raises(ValueError, match="do not fit"):
        build_module(tiny_config(sim_root, extra=[f"model.init_from={start}", "model.config.architecture.hidden=16"]))


def test_lightning_arguments_and_tensorboard_reach_the_trainer(sim_root, tmp_path):
    """``trainer.accumulate_grad_batches`` (any Trainer argument) reaches Lightning, and ``trainer.tensorboard``
    writes a TensorBoard log beside the CSV one."""
    pytest.importorskip("tensorboardX")
    config = tiny_config(sim_root, extra=["trainer.accumulate_grad_batches=2", "trainer.tensorboard=true",
                                          "trainer.max_epochs=1"])  # fmt: skip
    summary = train(config, tmp_path / "run", quiet=True)
    assert summary["global_step"] == 3  # six batches, two per optimizer step
    assert list((tmp_path / "run" / "tensorboard").rglob("events.out.tfevents.*"))
    assert (tmp_path / "run" / "logs").is_dir()
