import json
import subprocess
import sys

import pytest
import yaml

from swift_pyg.cli import main


def test_simulate_writes_ngsim_files_summary_and_plot(tmp_path, capsys):
    main(
        [
            "simulate",
            "--demand",
            "1000",
            "--minutes",
            "0.5",
            "--length",
            "800",
            "--ramp-demand",
            "0",
            "--out",
            str(tmp_path),
        ]
    )
    stem = tmp_path / "sim-demand1000-seed0"
    assert stem.with_suffix(".txt").stat().st_size > 0 and stem.with_suffix(".png").stat().st_size > 0
    summary = json.loads(stem.with_suffix(".json").read_text())
    assert summary["vehicles_recorded"] > 0
    assert "vehicle-steps" in capsys.readouterr().out


def test_demo_trains_evaluates_and_reports(tmp_path, capsys):
    main(
        [
            "demo",
            "--out",
            str(tmp_path),
            "--minutes",
            "0.25",
            "--train-minutes",
            "0.1",
            "--epochs",
            "1",
            "--graph-scenes",
            "20",
            "data.window.stride_sec=2",
        ]
    )
    metrics = json.loads((tmp_path / "metrics.json").read_text())["models"]
    assert set(metrics) == {"swift", "lstm", "constant_velocity"}
    cv = metrics["constant_velocity"]
    assert cv["n_windows"] > 50 and len(cv["rmse"]) == 5 and cv["per_regime"]
    assert all(a < b for a, b in zip(cv["rmse"], cv["rmse"][1:])), "errors grow with the horizon"
    assert all(len(metrics[m]["rmse"]) == 5 for m in metrics)
    for path in ("metrics.md", "graphs/graph_report.json", "prediction.png", "runs/swift/checkpoints/last.ckpt"):
        assert (tmp_path / path).is_file(), path
    out = capsys.readouterr().out
    assert "RMSE 5 s" in out and "constant_velocity" in out


def test_prepare_names_a_missing_folder(tmp_path):
    with pytest.raises(SystemExit, match="no such folder"):
        main(["prepare", "--raw", str(tmp_path / "nope"), "--root", str(tmp_path)])


def report_on_simulated_traffic(kind: str, tmp_path, *extra: str):
    out = tmp_path / "report"
    data = ["--data", "sim", "--root", str(tmp_path / "data"), "--minutes", "0.5"]
    main(["report", kind, *data, "--out", str(out), *extra])


def test_report_graphs_on_simulated_traffic(tmp_path, capsys):
    report_on_simulated_traffic("graphs", tmp_path, "--max-scenes", "64", "graph.schedule.iterations=50")
    result = json.loads((tmp_path / "report" / "graph_report.json").read_text())
    assert result["scenes"] == 64 and result["settings"]["graph"]["schedule"]["iterations"] == 50
    assert "| overall | E_op |" in capsys.readouterr().out


def test_report_needs_raw_files_for_ngsim(tmp_path):
    with pytest.raises(SystemExit, match="needs the folder of its raw files"):
        main(["report", "graphs", "--data", "ngsim", "--root", str(tmp_path), "--out", str(tmp_path)])


def test_report_regimes_on_simulated_traffic(tmp_path, capsys):
    report_on_simulated_traffic("regimes", tmp_path)
    result = json.loads((tmp_path / "report" / "regime_report.json").read_text())
    shares = result["groups"]["overall"]
    assert shares["free_share"] + shares["synchronized_share"] + shares["congested_share"] == pytest.approx(1.0)
    assert {"location free", "location synchronized", "location congested"} <= set(result["groups"])
    assert "| overall |" in capsys.readouterr().out


def test_prepare_builds_the_cache_that_training_reads(tmp_path, capsys):
    from swift_pyg.config import dataset_from_config

    from .conftest import tiny_config

    root = tmp_path / "data"
    main(["prepare", "sim", "--root", str(root), "--minutes", "0.25", "data.window.stride_sec=2.0"])
    assert "train:" in capsys.readouterr().out
    files = sorted((root / "processed").rglob("*.pt"))
    stamps = [p.stat().st_mtime_ns for p in files]
    dataset = dataset_from_config(tiny_config(root), "train", log=False)  # the training tests' configuration
    assert [p.stat().st_mtime_ns for p in files] == stamps and len(list((root / "processed").iterdir())) == 1
    assert "edge_index" in dataset[0] and "regime" in dataset[0]


def test_version_and_python_dash_m(capsys):
    import subprocess
    import sys

    import swift_pyg

    with pytest.raises(SystemExit):
        main(["--version"])
    assert capsys.readouterr().out.strip() == f"swift-pyg {swift_pyg.__version__}" != "swift-pyg unknown"
    result = subprocess.run([sys.executable, "-m", "swift_pyg", "--version"], capture_output=True, text=True)
    assert result.returncode == 0 and result.stdout.strip() == f"swift-pyg {swift_pyg.__version__}"


def test_a_missing_extra_is_named_with_its_install_command(monkeypatch, tmp_path):
    def without_lightning(*args):
        raise ModuleNotFoundError("No module named 'lightning'", name="lightning")

    monkeypatch.setattr("swift_pyg.workflows.train_run", without_lightning)
    with pytest.raises(SystemExit, match=r"swift-pyg: error: train needs lightning: pip install 'swift_pyg\[train\]'"):
        main(["train", "--out", str(tmp_path / "run")])


def test_help_and_version_import_nothing_heavy():
    """``swift-pyg --help``, ``--version`` and the help of a command whose options name no dataset answer without
    importing torch (imports deferred: the help answers in well under 2 s)."""
    code = (
        "import sys; from swift_pyg.cli import main\n"
        "for argv in (['--help'], ['--version'], ['train', '--help'], ['config', '--help']):\n"
        "    try:\n        main(argv)\n    except SystemExit:\n        pass\n"
        "assert 'torch' not in sys.modules, sorted(m for m in sys.modules if m.startswith('torch'))[:5]\n"
    )
    result = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=60)
    assert result.returncode == 0, result.stderr[-2000:]
    assert "usage: swift-pyg" in result.stdout and "swift-pyg 0" in result.stdout


def test_config_lists_the_shipped_configurations_and_prints_a_resolved_one(capsys):
    main(["config"])
    listed = capsys.readouterr().out
    assert all(name in listed for name in ("sim", "ngsim", "highd", "interaction", "lstm"))
    main(["config", "ngsim", "data.source=interaction", "data.raw=x"])
    printed = yaml.safe_load(capsys.readouterr().out)
    assert printed["data"]["source"] == "interaction" and printed["model"]["name"] == "swift"


def test_prepare_takes_overrides_without_a_dataset_named(tmp_path):
    """``swift-pyg prepare --config highd data.raw=DIR`` (the README's): the override is not taken for the optional
    dataset name; a name that is no dataset is an error listing them."""
    with pytest.raises(SystemExit, match=f"HighD: no raw files .* in {tmp_path}"):
        main(["prepare", "--config", "highd", f"data.raw={tmp_path}"])
    with pytest.raises(SystemExit, match="prepare: unknown dataset 'highdd'; one of"):
        main(["prepare", "highdd"])
