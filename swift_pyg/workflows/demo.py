"""The main job on the built-in simulator's traffic: train SWIFT and the LSTM baseline, evaluate both against
constant velocity (overall and per regime), and write the metrics table, the graph report and a plot."""

from __future__ import annotations

import time
from pathlib import Path

from ..checkpoint import best_checkpoint, load_model
from ..config import dataset_from_config, graph_spec, load_config, max_time, protocol, validate
from ..models.registry import build_model
from ..sim.calibration import DEFAULT_DRIVERS
from ..train.fit import train
from .evaluation import evaluation_table
from .prediction import plot_scene
from .reports import write_graph_report

#: The models the demo trains, each under the same budget.
TRAINED = ("swift", "lstm")


def run_demo(
    out: str | Path,
    minutes: float = 3.0,
    train_minutes: float = 3.0,
    epochs: int = 8,
    graph_scenes: int = 300,
    seed: int = 0,
    overrides=(),
) -> dict:
    """Simulate ``minutes`` of each regime scenario, train SWIFT and the LSTM under one budget, ``train_minutes``
    of wall-clock time or ``epochs`` (also the span of the learning-rate schedule), whichever ends first, and
    write into ``out``:
    ``metrics.md`` / ``metrics.json``, ``graphs/``, ``prediction.png`` and ``runs/`` (reused when present).
    ``overrides``: ``key.sub=value`` pairs of the runs' configuration (e.g. ``data.window.stride_sec=2``)."""
    start = time.perf_counter()
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    common = [
        f"data.root={out / 'data'}",
        f"data.options.minutes={minutes}",
        f"data.options.drivers={DEFAULT_DRIVERS}",
        f"seed={seed}",
        f"trainer.max_epochs={epochs}",
        *overrides,
    ]
    runs = {}
    for name in TRAINED:
        config = load_config(None, [*common, f"trainer.max_time={max_time(train_minutes)}"])
        if name == "lstm":
            config = validate({**config, "model": {"name": "lstm", "config": {}}})
        run = out / "runs" / name
        if (run / "checkpoints" / "last.ckpt").exists():
            print(f"{name}: reusing the run in {run}")
        else:
            print(f"training {name} for at most {train_minutes:g} min or {epochs} epochs")
            train(config, run, quiet=True)
        runs[name] = load_model(best_checkpoint(run))[0]
    test = dataset_from_config(config, "test", log=False)
    p = protocol(config)
    runs["constant_velocity"] = build_model("constant_velocity", {}, p)
    rows = evaluation_table(runs, test, p, out, title=f"simulated traffic, test split ({len(test)} windows)")
    write_graph_report(
        test,
        out / "graphs",
        graph_spec(config),
        title="simulated traffic, test",
        max_scenes=graph_scenes,
        seed=seed,
        progress=False,
        echo=False,
    )
    busiest = max(range(min(len(test), 500)), key=lambda i: int(test[i].num_nodes))
    plot_scene(runs["swift"], test[busiest], out / "prediction.png", title=f"SWIFT, test scene {busiest}")
    print(
        f"wrote {out / 'metrics.md'}, {out / 'graphs'}, {out / 'prediction.png'} in {time.perf_counter() - start:.0f} s"
    )
    return rows
