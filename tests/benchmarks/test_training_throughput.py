"""benchmarks/training_throughput.py --quick end to end: every part of the step timed, the ratios written."""

import json
import runpy

import torch
from torch.utils.flop_counter import FlopCounterMode

from swift_pyg.nn.attention import heads_attention
from swift_pyg.nn.fused import FusedAttention, FusedPairLayer
from swift_pyg.nn.graph_learner import torch_pair_layer

from ..conftest import requires_kernel
from .scripts import REPO, run_script, with_malloc_env


def test_quick_run_times_every_stage_and_writes_the_ratios(tmp_path, monkeypatch):
    with_malloc_env(monkeypatch)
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
    assert swift["gflop_per_step"] > 0 and swift["gflop_per_s"] > 0 and entry["swift_over_lstm_flops"] > 0
    assert 0 < swift["products_s"] < swift["model_step_s"] * 2 and 0 < swift["products_share"] < 1
    assert entry["swift_products_over_lstm_step"] > 0
    operators = list(swift["operators_s"].values())
    assert 0 < len(operators) <= 15 and operators == sorted(operators, reverse=True)
    assert swift["product_calls"] > 0 and swift["products_s"] < sum(swift["stages_s"].values())
    assert "largest operators by self time" in out
    assert "| synthetic | 1 | swift |" in out and "SWIFT / LSTM epoch" in out and "products alone" in out


def test_every_dataset_of_the_benchmark_resolves_its_configuration(tmp_path, monkeypatch):
    """The datasets the quick run leaves out: each one's configuration (shipped names and overrides) resolves."""
    namespace = throughput_namespace(monkeypatch)
    for data in namespace["DATA"]:
        for model in namespace["MODELS"]:
            config = namespace["config_of"](data, model, tmp_path, 2, False, 1, "bf16-mixed")
            assert config["trainer"]["threads"] == 1 and config["optim"]["lr"] == 0.0
            assert config["trainer"]["precision"] == "bf16-mixed"
            assert config["model"]["name"] == ("swift" if model == "swift" else "lstm")


def throughput_namespace(monkeypatch) -> dict:
    with_malloc_env(monkeypatch)
    monkeypatch.syspath_prepend(str(REPO / "benchmarks"))
    return runpy.run_path(str(REPO / "benchmarks" / "training_throughput.py"), run_name="throughput")


def products(formulas: dict, fn) -> int:
    """The counted products of ``fn()``'s forward and backward passes."""
    counter = FlopCounterMode(display=False, custom_mapping=formulas)
    with counter:
        fn().sum().backward()
    return counter.get_total_flops()


@requires_kernel
def test_the_flop_formulas_count_what_pytorch_counts_for_the_same_products(monkeypatch):
    """Each fused kernel's formula gives the count of its PyTorch operations (PyTorch's own formulas, or the
    products spelt out), and the LSTM's CPU layer gives 2 B L 4H (I + H) forward, twice that backward."""
    formulas = throughput_namespace(monkeypatch)["FLOP_FORMULAS"]
    g = torch.Generator().manual_seed(0)
    q, k, v = (torch.randn(5, rows, 64, generator=g, requires_grad=True) for rows in (6, 20, 20))
    fused = products(formulas, lambda: FusedAttention.apply(q, k, v, None, 4, None))
    assert fused == products(formulas, lambda: heads_attention(q, k, v, None, 4)) == 3 * 4 * 5 * 6 * 20 * 64
    target, source = torch.randn(4, 32, requires_grad=True), torch.randn(4, 32, requires_grad=True)
    geometry, weight = torch.randn(12, 6, requires_grad=True), torch.randn(32, 6, requires_grad=True)
    i, j, scale = torch.arange(12) % 4, torch.arange(12) // 3, torch.rand(12, 4)
    pair = products(formulas, lambda: FusedPairLayer.apply(target, source, geometry, weight, i, j, scale))
    assert pair == products(formulas, lambda: torch_pair_layer(target, source, geometry, weight, i, j, scale))
    assert pair == 3 * 2 * 12 * 6 * 32  # forward, and the gradients of the weight and the geometry
    lstm, x = torch.nn.LSTM(8, 16, batch_first=True), torch.randn(3, 5, 8, requires_grad=True)
    assert products(formulas, lambda: lstm(x)[0]) == 3 * 2 * 3 * 5 * 64 * (8 + 16)


def test_the_product_clock_times_the_products_alone(monkeypatch):
    """Every product call of a linear layer's forward and backward passes is counted, and nothing else."""
    clock_type = throughput_namespace(monkeypatch)["ProductClock"]
    layer, x = torch.nn.Linear(8, 4), torch.randn(5, 8, requires_grad=True)
    with clock_type() as clock:
        torch.relu(layer(x)).sum().backward()  # addmm; the input's and the weight's gradients: two mm
    assert clock.calls == 3 and clock.seconds > 0
    with clock_type() as clock:
        (x * 2).exp().sum().backward()
    assert clock.calls == 0 and clock.seconds == 0


@requires_kernel
def test_the_product_operators_are_the_ones_the_profiler_times(monkeypatch):
    """The operators whose time is read as the products' are those a profiled step names, the fused ones too."""
    operators = throughput_namespace(monkeypatch)["PRODUCT_OPERATORS"]
    q, k, v = (torch.randn(2, rows, 32, requires_grad=True) for rows in (3, 8, 8))
    layer = torch.nn.Linear(32, 16)
    with torch.profiler.profile() as prof:
        (layer(FusedAttention.apply(q, k, v, None, 2, None)).sum() + layer.weight.sum()).backward()
    names = {e.key for e in prof.key_averages()}
    timed = names & operators
    assert {"aten::addmm", "aten::mm", "swift_pyg::attention_forward", "swift_pyg::attention_backward"} <= timed
    assert not any(name.startswith(("aten::add_", "aten::sum", "aten::t")) for name in timed)
