"""swift-pyg train / evaluate / predict / plot end to end on a tiny simulated dataset, and their errors."""

import json

import pytest

from swift_pyg.cli import main
from swift_pyg.data import scene_to_json

from ..conftest import tiny_overrides


@pytest.fixture(scope="module")
def run(sim_root, tmp_path_factory):
    out = tmp_path_factory.mktemp("run")
    main(["train", "--config", "sim", "--out", str(out), "--epochs", "1", *tiny_overrides(sim_root)])
    return out


@pytest.mark.reliability("silent acceptance", "clear error")
def test_train_evaluate_predict_plot(run, tmp_path, capsys):
    assert (run / "config.yaml").is_file() and (run / "logs").is_dir()
    checkpoint = str(run / "checkpoints" / "last.ckpt")
    from swift_pyg.checkpoint import load_model
    from swift_pyg.config import graph_spec

    model, hparams = load_model(checkpoint)  # the graph spec travels in the checkpoint
    assert model.graph == graph_spec(hparams["run_config"]) and model.graph.per_regime
    capsys.readouterr()
    main(["inspect", checkpoint])  # a real Lightning checkpoint, stamped with the format
    info = json.loads(capsys.readouterr().out)
    assert info["format"] == 1 and info["model"] == "swift" and info["epoch"] >= 0 and info["data"]["source"] == "sim"
    main(
        ["evaluate", "--checkpoint", checkpoint, "--out", str(tmp_path / "eval"), "trainer.max_epochs=7"]
    )  # overrides apply to the checkpoint's own configuration
    with pytest.raises(SystemExit, match="trainer.max_epoch"):
        main(["evaluate", "--checkpoint", checkpoint, "trainer.max_epoch=7"])
    metrics = json.loads((tmp_path / "eval" / "metrics.json").read_text())["models"]
    assert set(metrics) == {"swift", "constant_velocity"} and len(metrics["swift"]["rmse"]) == 5
    assert "| swift | all |" in (tmp_path / "eval" / "metrics.md").read_text()
    main(["evaluate", "--checkpoint", checkpoint, "--split", "all", "--out", str(tmp_path / "all")])
    everything = json.loads((tmp_path / "all" / "metrics.json").read_text())["models"]["swift"]["n_windows"]
    assert everything > metrics["swift"]["n_windows"]  # every window of the folder, for cross-set evaluation

    main(["predict", "--checkpoint", checkpoint, "--index", "2", "--out", str(tmp_path / "pred.json")])
    pred = json.loads((tmp_path / "pred.json").read_text())
    modes = pred["agents"][0]["modes"]
    assert pred["frame"] == "world" and len(modes) == 2 and len(modes[0]["trajectory"]) == 25
    assert sum(m["probability"] for m in modes) == pytest.approx(1.0, abs=1e-5)
    assert modes[0]["probability"] >= modes[1]["probability"]

    from tests.data.test_scene import make_scene

    scene_file = tmp_path / "scene.json"
    scene_to_json(make_scene(n=4, seed=1), scene_file)
    main(["predict", "--checkpoint", checkpoint, "--scene", str(scene_file), "--out", str(tmp_path / "p2.json")])
    assert len(json.loads((tmp_path / "p2.json").read_text())["agents"]) == 4
    main(["plot", "--checkpoint", checkpoint, "--scene", str(scene_file), "--out", str(tmp_path / "scene.png")])
    assert (tmp_path / "scene.png").stat().st_size > 10_000
    fast = tmp_path / "fast.json"  # 10 Hz, 6 history steps: not the highway protocol's time base
    scene_to_json(make_scene(n=3, h=6, seed=2, dt=0.1), fast)
    with pytest.raises(SystemExit, match=r"fast.json: sampled every 0.1 s with 6 history steps; the model's protocol "
                       r"'highway' takes 0.2 s and 16 steps"):  # fmt: skip
        main(["predict", "--checkpoint", checkpoint, "--scene", str(fast)])


def test_plot_per_regime_puts_models_side_by_side(run, tmp_path, capsys):
    """The paper's regime-wise comparison: one scene of each regime per row, the checkpoints (SWIFT, SWIFT*)
    and constant velocity side by side."""
    checkpoint = str(run / "checkpoints" / "last.ckpt")
    out = tmp_path / "regimes.png"
    main(["plot", "--checkpoint", checkpoint, "--checkpoint", checkpoint, "--per-regime", "--out", str(out)])
    printed = capsys.readouterr().out
    assert "scene" in printed and out.stat().st_size > 20_000
    labelled = ["--checkpoint", f"SWIFT={checkpoint}", "--checkpoint", f"SWIFT*={checkpoint}"]
    main(["plot", *labelled, "--per-regime", "--out", str(out)])
    assert "(SWIFT, SWIFT*)" in capsys.readouterr().out
    from swift_pyg.checkpoint import load_model
    from swift_pyg.config import dataset_from_config
    from swift_pyg.workflows.prediction import regime_scenes

    dataset = dataset_from_config(load_model(checkpoint)[1]["run_config"], "test", log=False)
    chosen = regime_scenes(dataset)
    assert chosen and all(
        int(dataset[i].regime) == ["free", "synchronized", "congested"].index(r) for r, i in chosen.items()
    )
    with pytest.raises(SystemExit, match="several --checkpoint"):
        main(["plot", "--checkpoint", checkpoint, "--checkpoint", checkpoint, "--out", str(out)])


@pytest.mark.reliability("resume and checkpoints", "clear error")
def test_clear_errors(run, sim_root, tmp_path):
    with pytest.raises(SystemExit, match="trainer.max_epochs"):
        main(["train", "--out", str(tmp_path / "x"), "trainer.max_epoch=1"])
    with pytest.raises(SystemExit, match="does not exist"):
        main(["train", "--config", str(tmp_path / "nope.yaml"), "--out", str(tmp_path / "x")])
    with pytest.raises(SystemExit, match="already holds a run"):
        main(["train", "--out", str(run), *tiny_overrides(sim_root)])
    with pytest.raises(SystemExit, match="no checkpoint"):
        main(["train", "--out", str(tmp_path / "fresh"), "--resume", *tiny_overrides(sim_root)])
    with pytest.raises(SystemExit, match="does not exist"):
        main(["evaluate", "--checkpoint", str(tmp_path / "missing.ckpt")])
    (tmp_path / "junk.ckpt").write_bytes(b"not a checkpoint")
    with pytest.raises(SystemExit, match="cannot be read"):
        main(["evaluate", "--checkpoint", str(tmp_path / "junk.ckpt")])
    checkpoint = str(run / "checkpoints" / "last.ckpt")
    with pytest.raises(SystemExit, match="another model configuration.*hidden"):
        main(["evaluate", "--checkpoint", checkpoint, "--config", "sim", *tiny_overrides(sim_root)[:-3]])
    bad_scene = tmp_path / "bad.json"
    bad_scene.write_text('{"x": [], "colour": 1}')
    with pytest.raises(SystemExit, match="unknown scene fields"):
        main(["predict", "--checkpoint", checkpoint, "--scene", str(bad_scene)])
