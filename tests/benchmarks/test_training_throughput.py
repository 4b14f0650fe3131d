"""benchmarks/training_throughput.py --quick end to end: every part of the step timed, the ratios written."""

import json
import runpy

from .scripts import REPO, run_script

MALLOC_ENV = runpy.run_path(str(REPO / "benchmarks" / "_common.py"))["MALLOC_ENV"]


def test_quick_run_times_every_stage_and_writes_the_ratios(tmp_path, monkeypatch):
    for key, value in MALLOC_ENV.items():  # as after the script's own re-execution with them
        monkeypatch.setenv(key, value)
    out = run_script("training_throughput.py", "--quick", "--threads", "1", "--out", str(tmp_path),
                     "--work", str(tmp_path / "work"))  # fmt: skip
    result = json.loads((tmp_path / "training_throughput.json").read_text())
    entry = result["datasets"]["synthetic"]
    assert result["precision"] == "32-true"
    assert set(entry["loop_over_model"]) == {"swift", "lstm"} and entry["swift_over_lstm_epoch"]["fastest"] > 0
    swift = entry["by_threads"]["1"]["swift"]
    for stage in ("history", "learner", "interaction", "static_encoder", "dynamic_encoder", "hybrid_decoder", "head"):
        assert swift["stages_s"][f"forward: {stage}"] > 0 and f"backward: {stage}" in swift["stages_s"]
    for term in ("trajectory_loss", "regime_loss", "interaction_loss"):
        assert f"loss: {term}" in swift["stages_s"]
    assert swift["loop_parts_s"]["data loading and collation"] > 0 and swift["loop_step_s"] > 0
    assert "| synthetic | 1 | swift |" in out and "SWIFT / LSTM epoch" in out


def test_every_dataset_of_the_benchmark_resolves_its_configuration(tmp_path, monkeypatch):
    """The datasets the quick run leaves out: each one's configuration (shipped names and overrides) resolves."""
    for key, value in MALLOC_ENV.items():  # the script re-executes itself without them
        monkeypatch.setenv(key, value)
    monkeypatch.syspath_prepend(str(REPO / "benchmarks"))
    namespace = runpy.run_path(str(REPO / "benchmarks" / "training_throughput.py"), run_name="throughput")
    for data in namespace["DATA"]:
        for model in namespace["MODELS"]:
            config = namespace["config_of"](data, model, tmp_path, 2, False, 1, "bf16-mixed")
            assert config["trainer"]["threads"] == 1 and config["optim"]["lr"] == 0.0
            assert config["trainer"]["precision"] == "bf16-mixed"
            assert config["model"]["name"] == ("swift" if model == "swift" else "lstm")
