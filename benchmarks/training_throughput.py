"""Where a training step's time goes, for SWIFT and the LSTM, on real batches: data loading and collation,
each stage of the model's forward pass, each loss term, backward, gradient clipping and the optimizer, and what
the Lightning loop adds, at one and at two threads.

    python benchmarks/training_throughput.py [--data accuracy_sim,per_target,synthetic] [--threads 1,2]
        [--models swift,lstm] [--batches 30] [--precision 32-true|bf16-mixed] [--quick] [--out DIR]

Data (:data:`DATA`): ``accuracy_sim``, the accuracy table's simulated set (``swift-pyg experiment accuracy``);
``per_target``, per-target 100 m scenes of the CommonRoad US-101 recordings (``data.window.neighbour_range=100``,
``scenes=per_target``); ``synthetic``, 32 scenes of 30 agents per batch (``_common.synthetic_scene``). Each
dataset's first ``--batches`` training batches, in the order the training loop draws them, are timed:

* ``model step``: forward (decoding the scored agents, as the training loop does), the model's loss, backward,
  gradient clipping and AdamW on the collated batches, what the model itself costs; the same steps again with
  every stage timed (the direct children of the model by forward hooks, the functions the model calls between
  them by wrappers), for the shares;
* ``loop step``: the same batches through Lightning's ``Trainer.fit`` as ``swift-pyg train`` builds it (the
  data module's loader, logging, torchmetrics, checkpoint and early-stopping callbacks), one step timed from the
  start of a batch to the start of the next, so that loading and collation are in it; Lightning's
  ``SimpleProfiler`` says where the loop's own time goes;
* ``epoch``: the loop step times the training batches of an epoch, plus the validation steps and the epoch's end
  (checkpointing) measured in the same run.
* ``GFLOP / step``: the matrix products of the model step (:func:`step_flops`), and the rate the model step
  runs them at: how much of the gap between two models is arithmetic and how much the speed of doing it;
  ``products ms``: the time per step in the operators that do them, each call timed inside a step run without
  the profiler (:class:`ProductClock`), and their share of the model step. SWIFT's products alone over the LSTM's
  whole step is a floor under SWIFT / LSTM that no work on the rest of SWIFT's step can go below; the operator
  table lists the step's largest operators by self time under torch.profiler (``operators_s``), where the rest of
  the step goes.

The learning rate is 0 (AdamW still computes every update) so that every timed step does the same work: with a
learning rate the learned graph, hence interaction reasoning's cost, changes from step to step on the first
batches. The first ``WARMUP`` steps of every pass are left out (first calls, the allocator). Writes
``training_throughput.json`` and ``.md``: per dataset ``loop_over_model`` (the loop's step over the model's own
step on the same batches), ``swift_over_lstm_epoch`` (SWIFT's epoch over the LSTM's) and ``swift_over_lstm_flops``
(its matrix-product FLOPs per step over the LSTM's) and ``swift_products_over_lstm_step``, at the fastest
thread count, and every figure at each thread
count. ``--precision bf16-mixed`` times both steps under autocast to bfloat16 (Lightning's ``trainer.precision``
of that name; the model step's forward and loss under ``torch.autocast``).
"""

from __future__ import annotations

import copy
import statistics
import sys
import tempfile
import time
from contextlib import contextmanager, nullcontext
from pathlib import Path

from _common import REPO, parser, selected, synthetic_scene, threads, with_malloc_settings, write

with_malloc_settings()  # before anything allocates

import lightning as L  # noqa: E402
import torch  # noqa: E402
from lightning.pytorch.profilers import SimpleProfiler  # noqa: E402
from torch.profiler import profile  # noqa: E402
from torch.utils._python_dispatch import TorchDispatchMode  # noqa: E402
from torch.utils.flop_counter import FlopCounterMode, flop_registry  # noqa: E402
from torch_geometric.loader import DataLoader  # noqa: E402

import swift_pyg.models.swift as swift_module  # noqa: E402
from swift_pyg.config import load_config  # noqa: E402
from swift_pyg.kernels import ops  # noqa: E402, F401 - registers torch.ops.swift_pyg
from swift_pyg.report_io import markdown_table  # noqa: E402
from swift_pyg.smallworld import SmallWorldSpec  # noqa: E402
from swift_pyg.train.data import TrajectoryDataModule  # noqa: E402
from swift_pyg.train.fit import build_module, build_trainer  # noqa: E402

SHARED = REPO.parent / "shared" / "data"
WARMUP = 3
#: Synthetic batches: agents per scene, scenes per batch (``--quick``: a little of each, the plumbing only).
SYNTHETIC, QUICK_SYNTHETIC = (30, 32), (8, 4)
#: The datasets: configuration files and overrides (``None``: synthetic scenes).
DATA = {
    "accuracy_sim": (
        ["sim"],
        ["data.options.minutes=8", "data.window.stride_sec=2.0", "data.options.drivers=null", "data.seed=0"],
    ),
    "per_target": (
        None,
        [
            "data.source=commonroad",
            f"data.raw={SHARED / 'commonroad' / 'US101'}",
            "data.window.neighbour_range=100",
            "data.window.scenes=per_target",
        ],
    ),
    "synthetic": None,
}
MODELS = {"swift": [], "lstm": ["model.name=lstm", "model.config.hidden=64"]}
#: The trainer precisions timed: float32, and autocast to bfloat16.
PRECISIONS = ("32-true", "bf16-mixed")
#: The functions SWIFT calls between its stage modules (timed by wrappers; the rest of the forward pass is
#: the stage modules themselves) and its loss terms.
SWIFT_FUNCTIONS = ("history_features", "data_statistics", "dense_batch", "extrapolate", "offsets_and_scales",
                   "radius_edges", "trajectory_loss", "regime_loss", "interaction_loss", "total_loss")  # fmt: skip
LOSS_TERMS = ("trajectory_loss", "regime_loss", "interaction_loss", "total_loss")


def config_of(data: str, model: str, root: Path, batches: int, quick: bool, count: int, precision: str) -> dict:
    files, overrides = DATA[data] or (None, [])
    quick_data = ["data.options.minutes=0.5"] if quick and data == "accuracy_sim" else []
    limits = [f"trainer.limit_train_batches={batches + WARMUP}", "trainer.limit_val_batches=10", "trainer.max_epochs=1"]
    fixed = ["optim.lr=0.0", f"trainer.threads={count}", f"trainer.precision={precision}"]  # as measured
    return load_config(
        list(files or []),
        [*overrides, *quick_data, *MODELS[model], f"data.root={root / data}", *fixed, *limits],
    )


def synthetic_loader(batches: int, quick: bool) -> DataLoader:
    agents, scenes = QUICK_SYNTHETIC if quick else SYNTHETIC
    data = [synthetic_scene(agents, seed) for seed in range(batches * scenes)]
    return DataLoader(data, batch_size=scenes)


def loaders(config: dict, data: str, batches: int, quick: bool):
    """The training loader as the training loop builds it (epoch 0's order) and the validation loader."""
    if DATA[data] is None:
        return synthetic_loader(batches + WARMUP, quick), synthetic_loader(2 if quick else 10, quick)
    module = TrajectoryDataModule(config)
    module.prepare_data()
    module.setup()
    return module.train_dataloader(), module.val_dataloader()


def loading_times(loader, count: int) -> tuple[list, list]:
    """Seconds to draw and collate each of the first ``count`` batches, and the batches."""
    seconds, batches, it = [], [], iter(loader)
    for _ in range(count):
        start = time.perf_counter()
        batches.append(next(it))
        seconds.append(time.perf_counter() - start)
    return seconds, batches


@contextmanager
def stage_timer(model: torch.nn.Module, functions=()):
    """Adds each stage's seconds to the yielded dict: the model's direct children (forward hooks) and the named
    functions of :mod:`swift_pyg.models.swift` it calls (wrapped while the block runs)."""
    seconds, handles, started = {}, [], {}

    def pre(name):
        return lambda module, args: started.__setitem__(name, time.perf_counter())

    def post(name):
        return lambda module, args, out: seconds.__setitem__(
            name, seconds.get(name, 0.0) + time.perf_counter() - started[name]
        )

    for name, child in model.named_children():
        handles += [child.register_forward_pre_hook(pre(name)), child.register_forward_hook(post(name))]
        back = f"backward: {name}"
        handles.append(child.register_full_backward_pre_hook(lambda module, grad, b=back: pre(b)(module, grad)))
        handles.append(child.register_full_backward_hook(lambda module, gi, go, b=back: post(b)(module, gi, go)))

    def wrapped(name, fn):
        def timed(*args, **kwargs):
            start = time.perf_counter()
            try:
                return fn(*args, **kwargs)
            finally:
                seconds[name] = seconds.get(name, 0.0) + time.perf_counter() - start

        return timed

    originals = {name: getattr(swift_module, name) for name in functions}
    distances = SmallWorldSpec.distances
    try:
        for name, fn in originals.items():
            setattr(swift_module, name, wrapped(name, fn))
        if functions:
            SmallWorldSpec.distances = wrapped("scene_distances", distances)
        yield seconds
    finally:
        for name, fn in originals.items():
            setattr(swift_module, name, fn)
        SmallWorldSpec.distances = distances
        for handle in handles:
            handle.remove()


def model_steps(module, batches, clip: float, functions=None, forward=None, precision="32-true") -> tuple[list, dict]:
    """The model's own steps on ``batches`` (forward, loss, backward, clipping, AdamW), each timed, the warm-up
    steps first; with ``functions`` (a tuple, maybe empty), also the seconds per stage (the model's children) and
    phase and of those functions, summed over the steps after the warm-up: the stages' hooks are attached only
    then, so that the plain and compiled steps (``functions=None``) run without them. ``forward``: the model's
    forward pass as another callable (``torch.compile(model)``); ``precision`` ``bf16-mixed``: forward and loss
    under autocast to bfloat16, as Lightning's mixed precision runs them."""
    model = module.model
    forward = model if forward is None else forward
    optimizer = torch.optim.AdamW(model.parameters(), lr=0.0, weight_decay=module.hparams.weight_decay, fused=True)
    spans, totals = [], {}
    autocast = torch.autocast("cpu", dtype=torch.bfloat16) if precision == "bf16-mixed" else nullcontext()
    for index, batch in enumerate(batches):
        with nullcontext({}) if functions is None else stage_timer(model, functions) as seconds:
            t0 = time.perf_counter()
            with autocast:
                out = forward(batch, agents=batch.target_mask)  # as the training loop decodes them
                t1 = time.perf_counter()
                loss = model.loss(batch, out)["total"]
            t2 = time.perf_counter()
            optimizer.zero_grad()
            loss.backward()
            t3 = time.perf_counter()
            torch.nn.utils.clip_grad_norm_(model.parameters(), clip)
            optimizer.step()
            t4 = time.perf_counter()
        spans.append(t4 - t0)
        if index < WARMUP:
            continue
        backward_stages = {k: v for k, v in seconds.items() if k.startswith("backward: ")}
        forward_stages = {k: v for k, v in seconds.items() if k not in LOSS_TERMS and k not in backward_stages}
        phases = {
            **{f"forward: {k}": v for k, v in forward_stages.items()},
            "forward: other": (t1 - t0) - sum(forward_stages.values()),
            **{f"loss: {k}": v for k, v in seconds.items() if k in LOSS_TERMS},
            "loss: other": (t2 - t1) - sum(v for k, v in seconds.items() if k in LOSS_TERMS),
            **backward_stages,
            "backward: other": (t3 - t2) - sum(backward_stages.values()),
            "clip + optimizer": t4 - t3,
        }
        for key, value in phases.items():
            totals[key] = totals.get(key, 0.0) + value
    return spans, totals


def _lstm_layer_flops(input_shape, w_ih, w_hh, *args, out_shape=None, **kwargs) -> int:
    """One LSTM layer's products over a ``[B, L, I]`` (or ``[L, B, I]``) input: ``2 B L (4H I + 4H H)``."""
    return 2 * input_shape[0] * input_shape[1] * (w_ih[0] * w_ih[1] + w_hh[0] * w_hh[1])


def _attention_flops(q, k, *args, out_shape=None, **kwargs) -> int:
    """The fused attention's two products (scores, mix) over ``q [Nq, Lq, D]`` and ``k [B, Lk, D]``."""
    return 4 * q[0] * q[1] * k[1] * q[2]


def _sdpa_flops(q, k, *args, out_shape=None, **kwargs) -> int:
    """PyTorch's CPU attention over ``q [B, heads, Lq, Dh]`` and ``k [B, heads, Lk, Dh]``: scores and mix."""
    return 4 * q[0] * q[1] * q[2] * k[2] * q[3]


def _pair_layer_flops(target, source, geometry, weight, *args, out_shape=None, **kwargs) -> int:
    """The graph learner's pair layer: its pairs' geometry ``[P, F]`` through ``weight [C, F]``."""
    return 2 * geometry[0] * geometry[1] * weight[0]


#: Products of the operators that ``torch.utils.flop_counter`` does not count: the LSTM's CPU layer, PyTorch's CPU
#: attention and the fused kernels' products, each backward pass twice its forward pass (both factors' gradients;
#: the pair layer's geometry gradient only where it is asked for).
FLOP_FORMULAS = {
    torch.ops.aten._scaled_dot_product_flash_attention_for_cpu: _sdpa_flops,
    torch.ops.aten._scaled_dot_product_flash_attention_for_cpu_backward: lambda g, q, k, *a, **kw: (
        2 * _sdpa_flops(q, k)
    ),
    torch.ops.aten.mkldnn_rnn_layer: _lstm_layer_flops,
    torch.ops.aten.mkldnn_rnn_layer_backward: lambda i, w_ih, w_hh, *a, **k: 2 * _lstm_layer_flops(i, w_ih, w_hh),
    torch.ops.swift_pyg.attention_forward: _attention_flops,
    torch.ops.swift_pyg.attention_backward: lambda q, k, *a, **kw: 2 * _attention_flops(q, k),
    torch.ops.swift_pyg.pair_layer_forward: _pair_layer_flops,
    torch.ops.swift_pyg.pair_layer_backward: lambda t, s, g, w, i, j, scale, grad, geometry_grad, **k: (
        (1 + geometry_grad) * _pair_layer_flops(t, s, g, w)  # the weight's gradient, and the geometry's if asked
    ),
}


def step_flops(module, batches) -> list[int]:
    """The floating-point operations of matrix products in each batch's forward pass, loss and backward pass
    (``torch.utils.flop_counter``'s convention, with :data:`FLOP_FORMULAS`: elementwise work, the selective scans'
    recurrences, softmax and normalisation are not counted), on the operators the model step runs."""
    model, counts = module.model, []
    for batch in batches:
        counter = FlopCounterMode(display=False, custom_mapping=FLOP_FORMULAS)
        with counter:
            model.loss(batch, model(batch, agents=batch.target_mask))["total"].backward()
        model.zero_grad(set_to_none=True)
        counts.append(counter.get_total_flops())
    return counts


#: The operators :func:`step_flops` counts products of (torch's flop counter's and :data:`FLOP_FORMULAS`), by the
#: names torch.profiler gives them.
PRODUCT_OPERATORS = frozenset(
    op._qualified_op_name for op in (*flop_registry, *FLOP_FORMULAS) if hasattr(op, "_qualified_op_name")
)


#: How many of the step's operators, by self time, the operator table lists.
TOP_OPERATORS = 15


class ProductClock(TorchDispatchMode):
    """The wall-clock seconds of every call of a product operator (:data:`PRODUCT_OPERATORS`) run under it, each
    call timed alone, and the number of calls: the products' time inside a real step, without the profiler."""

    def __init__(self):
        super().__init__()
        self.seconds, self.calls = 0.0, 0

    def __torch_dispatch__(self, func, types, args=(), kwargs=None):
        if func._overloadpacket._qualified_op_name not in PRODUCT_OPERATORS:
            return func(*args, **(kwargs or {}))
        start = time.perf_counter()
        out = func(*args, **(kwargs or {}))
        self.seconds += time.perf_counter() - start
        self.calls += 1
        return out


def product_seconds(module, batches, clip: float, precision: str) -> tuple[float, float]:
    """Seconds per model step in the product operators (:class:`ProductClock`) and their calls per step, over the
    steps after the warm-up."""
    model_steps(module, batches[:WARMUP], clip, precision=precision)
    with ProductClock() as clock:
        model_steps(module, batches[WARMUP:], clip, precision=precision)
    steps = len(batches) - WARMUP
    return clock.seconds / steps, clock.calls / steps


def operator_seconds(module, batches, clip: float, precision: str) -> dict[str, float]:
    """Seconds per model step in every operator (self CPU time under ``torch.profiler``), over the steps after the
    warm-up, largest first; its overhead lengthens the many small operators' time more than the products'."""
    model_steps(module, batches[:WARMUP], clip, precision=precision)
    with profile() as prof:
        model_steps(module, batches[WARMUP:], clip, precision=precision)
    steps = len(batches) - WARMUP
    seconds = {e.key: e.self_cpu_time_total / 1e6 / steps for e in prof.key_averages()}
    return dict(sorted(seconds.items(), key=lambda item: -item[1]))


class StepClock(L.Callback):
    """The start time of every training batch, and the seconds of every validation batch."""

    def __init__(self):
        self.starts, self.end, self.val, self.val_start = [], None, [], None

    def on_train_batch_start(self, trainer, pl_module, batch, batch_idx):
        self.starts.append(time.perf_counter())

    def on_train_batch_end(self, trainer, pl_module, outputs, batch, batch_idx):
        self.end = time.perf_counter()

    def on_validation_batch_start(self, trainer, pl_module, batch, batch_idx, dataloader_idx=0):
        self.val_start = time.perf_counter()

    def on_validation_batch_end(self, trainer, pl_module, outputs, batch, batch_idx, dataloader_idx=0):
        self.val.append(time.perf_counter() - self.val_start)


def loop_steps(config: dict, module, train_loader, val_loader, work: Path) -> dict:
    """One epoch of ``config``'s Lightning loop over the loaders: step times, validation, the epoch end and
    SimpleProfiler's seconds per hook."""
    clock, profiler = StepClock(), SimpleProfiler(dirpath=work, filename="profile")
    trainer = build_trainer(config, work, quiet=True)
    trainer.callbacks.append(clock)
    trainer.profiler = profiler
    trainer.profiler._lightning_module = module
    start = time.perf_counter()
    trainer.fit(module, train_dataloaders=train_loader, val_dataloaders=val_loader)
    total = time.perf_counter() - start
    # a step from its batch's start to the next one's (loading included); the last to its end (then validation)
    steps = [b - a for a, b in zip(clock.starts, [*clock.starts[1:], clock.end])]
    hooks = {name: sum(values) for name, values in profiler.recorded_durations.items()}
    train_time = clock.end - clock.starts[0]
    return {
        "steps": steps[WARMUP:],
        "steps_all": steps,
        "val": clock.val,
        "epoch_end": total - train_time - sum(clock.val),
        "hooks": hooks,
    }


def measure(data: str, model: str, count: int, args, work: Path, flop_counts: dict) -> dict:
    """Every figure of ``model`` on ``data`` at ``count`` threads; ``flop_counts`` keeps each (data, model)'s
    per-batch FLOPs, which do not depend on the thread count, from its first measurement."""
    batches = args.batches
    config = config_of(data, model, work / "data", batches, args.quick, count, args.precision)
    train_loader, val_loader = loaders(config, data, batches, args.quick)
    loading, drawn = loading_times(train_loader, min(batches + WARMUP, len(train_loader)))
    module = build_module(config)
    initial = copy.deepcopy(module.state_dict())
    clip = config["trainer"]["gradient_clip_val"]
    compiled = {}
    with threads(count):
        spans = model_steps(module, drawn, clip, precision=args.precision)[0][WARMUP:]
        module.load_state_dict(initial)
        if (data, model) not in flop_counts:
            flop_counts[data, model] = step_flops(module, drawn[WARMUP:])
        flops = flop_counts[data, model]
        operators = operator_seconds(module, drawn, clip, args.precision)
        module.load_state_dict(initial)
        products, product_calls = product_seconds(module, drawn, clip, args.precision)
        module.load_state_dict(initial)
        if args.compile:  # torch.compile of the forward pass (the fused kernels are custom operators it traces)
            compiled_model = torch.compile(module.model)
            compiled_spans = model_steps(module, drawn, clip, forward=compiled_model, precision=args.precision)[0]
            compiled = {"compiled_first_steps_s": compiled_spans[:WARMUP],
                        "compiled_model_step_s": statistics.median(compiled_spans[WARMUP:])}  # fmt: skip
            module.load_state_dict(initial)
        functions = SWIFT_FUNCTIONS if model == "swift" else ()
        _, stages = model_steps(module, drawn, clip, functions, precision=args.precision)
        module.load_state_dict(initial)
        with tempfile.TemporaryDirectory(dir=work) as run:
            loop = loop_steps(config, module, train_loader, val_loader, Path(run))
    step = statistics.median(spans)
    loop_step = statistics.median(loop["steps"])
    per_step = {k: v / len(spans) for k, v in stages.items()}
    epoch = loop_step * len(train_loader) + statistics.median(loop["val"]) * len(val_loader) + loop["epoch_end"]
    return {
        "train_batches_per_epoch": len(train_loader),
        "val_batches_per_epoch": len(val_loader),
        "agents_per_batch": statistics.mean(b.num_nodes for b in drawn),
        "scenes_per_batch": statistics.mean(b.num_graphs for b in drawn),
        "loading_s": statistics.median(loading[WARMUP:] or loading),
        "model_step_s": step,
        "loop_step_s": loop_step,
        "loop_over_model": loop_step / step,
        "gflop_per_step": statistics.mean(flops) / 1e9,
        "gflop_per_s": sum(flops) / sum(spans) / 1e9,
        "products_s": products,
        "product_calls": product_calls,
        "products_share": products / step,
        "operators_s": dict(list(operators.items())[:TOP_OPERATORS]),
        "val_step_s": statistics.median(loop["val"]),
        "epoch_end_s": loop["epoch_end"],
        "epoch_minutes": epoch / 60,
        **compiled,
        "stages_s": per_step,
        "loop_parts_s": loop_parts(loop["hooks"], len(loop["steps"]) + WARMUP, statistics.mean(loop["steps_all"])),
    }


def stage_table(results: dict, data: str, count: int) -> str:
    rows = []
    for model, r in results.items():
        step = sum(r["stages_s"].values())
        rows += [[model, name, f"{1000 * s:.1f}", f"{100 * s / step:.1f}"] for name, s in r["stages_s"].items()]
    return f"Stages of the model step, {data}, {count} thread(s) (ms per step, % of the step):\n\n" + markdown_table(
        ["model", "stage", "ms", "%"], rows
    )


def operator_table(results: dict, data: str, count: int) -> str:
    rows = []
    for model, r in results.items():
        rows += [[model, name, f"{1000 * s:.1f}", "yes" if name in PRODUCT_OPERATORS else ""]
                 for name, s in r["operators_s"].items()]  # fmt: skip
    heading = (
        f"The step's {TOP_OPERATORS} largest operators by self time (torch.profiler), {data}, {count} thread(s) "
        "(ms per step):\n\n"
    )
    return heading + markdown_table(["model", "operator", "ms", "product"], rows)


def hook_table(results: dict, data: str, count: int) -> str:
    rows = []
    for model, r in results.items():
        rows += [
            [model, name, f"{1000 * v:.1f}", f"{100 * v / r['loop_step_s']:.1f}"]
            for name, v in r["loop_parts_s"].items()
        ]
    heading = (
        f"The loop's step in parts (SimpleProfiler), {data}, {count} thread(s) (ms per step, % of the loop step):\n\n"
    )
    return heading + markdown_table(["model", "part", "ms", "%"], rows)


#: SimpleProfiler's hooks of a training step, and the part each is shown as (``optimizer_step`` holds the
#: closure: training_step and backward).
LOOP_HOOKS = {
    "[_TrainingEpochLoop].train_dataloader_next": "data loading and collation",
    "[Strategy]SingleDeviceStrategy.training_step": "training_step (forward, loss, logging)",
    "[Strategy]SingleDeviceStrategy.backward": "backward",
    "[LightningModule]TrajectoryModule.optimizer_step": "optimizer_step",
}


def loop_parts(hooks: dict, steps: int, loop_step: float) -> dict:
    """Seconds per training step of each part of the loop's step (:data:`LOOP_HOOKS`), the optimizer step less
    its closure, and the rest (callbacks, logging, progress bar)."""
    per = {LOOP_HOOKS[k]: hooks.get(k, 0.0) / steps for k in LOOP_HOOKS}
    closure = per["training_step (forward, loss, logging)"] + per["backward"]
    per["clip + optimizer"] = per.pop("optimizer_step") - closure
    per["rest (callbacks, progress bar, hooks)"] = loop_step - sum(per.values())
    return per


def main():
    p = parser(__doc__)
    p.add_argument("--data", default=",".join(DATA), help="datasets, comma-separated")
    p.add_argument("--models", default=",".join(MODELS), help="models, comma-separated")
    p.add_argument("--threads", default="1,2", help="thread counts, comma-separated")
    p.add_argument("--batches", type=int, default=30, help="timed batches per pass (after the warm-up)")
    p.add_argument("--work", default=str(REPO / "benchmarks" / "results" / "throughput"), help="dataset caches")
    p.add_argument("--compile", action="store_true", help="also time the model step under torch.compile")
    p.add_argument("--precision", default="32-true", choices=PRECISIONS, help="the trainer's precision")
    args = p.parse_args()
    datasets = selected(p, "synthetic" if args.quick and args.data == ",".join(DATA) else args.data, DATA, "data")
    models = selected(p, args.models, MODELS, "models")
    counts = [int(c) for c in args.threads.split(",")]
    if args.quick:
        global WARMUP
        args.batches, WARMUP = min(args.batches, 2), 1
    work = Path(args.work)
    work.mkdir(parents=True, exist_ok=True)
    result = {"threads": counts, "batches": args.batches, "precision": args.precision, "datasets": {}}
    rows, sections, flop_counts = [], [], {}
    for data in datasets:
        per_count = {}
        for count in counts:
            per_count[count] = {m: measure(data, m, count, args, work, flop_counts) for m in models}
            print(f"{data}, {count} thread(s): done", file=sys.stderr)
            sections += [
                stage_table(per_count[count], data, count),
                operator_table(per_count[count], data, count),
                hook_table(per_count[count], data, count),
            ]
            for model, r in per_count[count].items():
                rows.append([data, count, model, f"{r['agents_per_batch']:.0f}", f"{1000 * r['loading_s']:.1f}",
                             f"{r['model_step_s']:.3f}", f"{r['gflop_per_step']:.2f}", f"{r['gflop_per_s']:.1f}",
                             f"{1000 * r['products_s']:.1f}", f"{100 * r['products_share']:.0f}",
                             f"{r['loop_step_s']:.3f}", f"{r['loop_over_model']:.2f}", r["train_batches_per_epoch"],
                             f"{r['epoch_minutes']:.2f}"])  # fmt: skip
        entry = {"by_threads": per_count}
        fastest = min(counts, key=lambda c: per_count[c][models[0]]["epoch_minutes"])
        entry["fastest_threads"] = fastest
        entry["loop_over_model"] = {m: per_count[fastest][m]["loop_over_model"] for m in models}
        if {"swift", "lstm"} <= set(models):
            entry["swift_over_lstm_epoch"] = {
                c: per_count[c]["swift"]["epoch_minutes"] / per_count[c]["lstm"]["epoch_minutes"] for c in counts
            }
            entry["swift_over_lstm_epoch"]["fastest"] = per_count[fastest]["swift"]["epoch_minutes"] / min(
                per_count[c]["lstm"]["epoch_minutes"] for c in counts
            )
            entry["swift_over_lstm_flops"] = (
                per_count[fastest]["swift"]["gflop_per_step"] / per_count[fastest]["lstm"]["gflop_per_step"]
            )
            # a floor under swift_over_lstm_epoch's model step: SWIFT's products alone against the LSTM's whole step
            entry["swift_products_over_lstm_step"] = (
                per_count[fastest]["swift"]["products_s"] / per_count[fastest]["lstm"]["model_step_s"]
            )
        result["datasets"][data] = entry
    columns = ["data", "threads", "model", "agents / batch", "loading ms", "model step s", "GFLOP / step", "GFLOP/s",
               "products ms", "products %", "loop step s", "loop / model", "batches / epoch", "epoch min"]  # fmt: skip
    summary = markdown_table(columns, rows)
    ratios = [
        f"- {data}: fastest at {e['fastest_threads']} thread(s); loop / model "
        + ", ".join(f"{m} {v:.2f}" for m, v in e["loop_over_model"].items())
        + (
            f"; SWIFT / LSTM epoch {e['swift_over_lstm_epoch']['fastest']:.2f}, matrix-product FLOPs per step "
            f"{e['swift_over_lstm_flops']:.2f}, SWIFT's products alone over the LSTM's model step "
            f"{e['swift_products_over_lstm_step']:.2f}"
            if "swift_over_lstm_epoch" in e
            else ""
        )
        for data, e in result["datasets"].items()
    ]
    ratios += [
        f"- {data}, {c} thread(s), {m} under torch.compile: model step {r['compiled_model_step_s']:.3f} s (eager "
        f"{r['model_step_s']:.3f} s), its first {WARMUP} steps (compiling) "
        + ", ".join(f"{t:.1f}" for t in r["compiled_first_steps_s"])
        + " s"
        for data, e in result["datasets"].items()
        for c, per_model in e["by_threads"].items()
        for m, r in per_model.items()
        if "compiled_model_step_s" in r
    ]
    text = "\n\n".join([f"Trainer precision: {args.precision}.", summary, "\n".join(ratios), *sections])
    print(text)
    write(__file__, args.out, result, text)


if __name__ == "__main__":
    main()
