"""Accuracy on dense traffic, trained to convergence: SWIFT against fair baselines and its own ablations.

    python benchmarks/accuracy.py [--data sim|us101] [--models swift,lstm,...] [--seeds 0,1] [--quick]
        [--max-minutes 30] [--max-epochs 60] [--patience 6] [--out DIR]

Every selected model is trained on one fixed dataset (``--data``, see :data:`DATA`) under the same rules:
early stopping on the validation loss (``--patience`` epochs), one epoch cap and one wall-clock cap, the
``plateau`` learning-rate schedule (halved when the validation loss stalls); the checkpoint of the lowest
validation loss is evaluated on the test split (RMSE at 1..5 s of the most probable mode, minADE and minFDE
over the modes, overall and per flow regime) and on every window of the CommonRoad US-101 scenes in
``--commonroad`` (cut as the training data is). Models (:data:`MODELS`): constant velocity, the LSTM
baseline, an MLP on the history alone and one with the 8 nearest neighbours, SWIFT, and SWIFT without SWIN,
without the Flow Regime Encoder and without interaction reasoning (pairwise).

Each run lives in ``<out>/accuracy/<data>/<model>/seed<k>/`` (config, checkpoints, CSV logs, ``result.json``):
a finished run is skipped, an interrupted one resumes from its last epoch, so the table is built over several
sittings. The table covers every finished run in the folder: mean and spread (half the range) over seeds,
written as ``accuracy_<data>.json`` / ``.md`` with the learning curves (validation RMSE at 5 s against epochs
and against training minutes) in ``accuracy_<data>.png``, and the minutes SWIFT needs to reach the LSTM's
best validation RMSE at 5 s. ``--quick`` runs the same code on a small dataset in a few minutes.
"""

from __future__ import annotations

import json
import time
from pathlib import Path
from typing import NamedTuple

from swift_pyg.config import dataset_from_config, load_config, protocol, transfer_dataset
from swift_pyg.protocol import HIGHWAY
from swift_pyg.report_io import markdown_table
from swift_pyg.runs import QUICK_SIM, QUICK_SWIFT
from swift_pyg.runs.caps import add_cap_arguments, caps_of
from swift_pyg.runs.ledger import (
    config_changes,
    fit_run,
    is_finished,
    mean_spread,
    run_model,
    stopped_by,
)
from swift_pyg.train import evaluate
from swift_pyg.train.evaluate import GRAPH_FIELDS
from swift_pyg.viz.backend import pyplot

from _common import REPO, parser, selected, write

SHARED = REPO.parent / "shared" / "data"

#: The datasets: a configuration file and the overrides that fix the benchmark's data, full and ``--quick``.
DATA = {
    # dense simulated traffic, every vehicle present, in the simulator's scenes (swift_pyg.data.registry's
    # SIMULATED_WINDOW: 100 m, one scene per road segment and t0 scoring every window in it)
    "sim": {
        "config": "configs/sim.yaml",
        # the uncalibrated drivers, whatever configs/sim.yaml's default: the table's runs share one dataset
        "overrides": ["data.options.minutes=8", "data.window.stride_sec=2.0", "data.options.drivers=null"],
        "quick": list(QUICK_SIM),
    },
    # the US-101 file on hand (2.45 agents per scene), its own 70/10/20 split by vehicle, +-90 ft scenes
    "us101": {
        "config": "configs/ngsim.yaml",
        "overrides": [f"data.raw={SHARED / 'ngsim' / 'us101'}"],
        "quick": ["data.window.stride_sec=4.0"],
    },
}


class Model(NamedTuple):
    """A row of the table: its model configuration file over the dataset's (``None``: the dataset file's SWIFT),
    further overrides (training changes measured as rows of their own) and default seeds."""

    file: str | None
    overrides: tuple = ()
    seeds: tuple = (0,)


MODELS = {
    "constant_velocity": Model("configs/models/constant_velocity.yaml"),
    "lstm": Model("configs/models/lstm.yaml", seeds=(0, 1)),
    "mlp_history": Model("configs/models/mlp.yaml"),
    "mlp_neighbours": Model("configs/models/mlp_neighbours.yaml"),
    "swift": Model(None, seeds=(0, 1)),
    "swift_without_swin": Model("configs/models/swift_without_swin.yaml"),
    "swift_without_fre": Model("configs/models/swift_without_fre.yaml"),
    "swift_pairwise": Model("configs/models/swift_pairwise.yaml"),
    # training choices, each measured against "swift": one mode (K = 1, RMSE's mode is the only one), one
    # scene per target (the same scored windows, each centred in its own scene, several times the scenes), and
    # L_c on the learner's probabilities before the threshold (the former default; gamma then learns from the
    # trajectory loss alone, where the default, L_c on E_le as the paper writes it, trains it too)
    "swift_one_mode": Model(None, ("model.config.modes=1",), seeds=(0, 1)),
    "swift_per_target": Model(None, ("data.window.scenes=per_target",)),
    "swift_l_c_on_probability": Model(None, ("model.config.interaction_loss_on=probability",), seeds=(0, 1)),
}

#: The SWIFT rows measured against the baselines (ratios, time to accuracy): SWIFT as the paper gives it (six modes)
#: and with one mode, the like-for-like comparison with the single-trajectory baselines for RMSE.
HEADLINE = ("swift", "swift_one_mode")
AT_5S = HIGHWAY.rmse_horizons.index(5.0)
DATA_SEED = 0  # one dataset (simulation, split) for every run; the run's seed sets the training only


def run_config(data: str, model: str, seed: int, args) -> dict:
    spec = DATA[data]
    entry = MODELS[model]
    files = [REPO / spec["config"]] + ([REPO / entry.file] if entry.file else [])
    limits = caps_of(args)
    quick = spec["quick"] + (list(QUICK_SWIFT) if model.startswith("swift") else []) if args.quick else []
    root = Path(args.out) / "accuracy" / data / "dataset"
    data = [f"data.root={root}", f"data.seed={DATA_SEED}"]
    overrides = [*spec["overrides"], *quick, *entry.overrides, *limits, *data, f"seed={seed}"]
    return load_config(files, overrides)


def commonroad_set(config: dict, args):
    """Every window of the CommonRoad US-101 scenes, cut as the training data is (None without the folder)."""
    if not Path(args.commonroad).is_dir():
        return None
    root = Path(config["data"]["root"]).parent / "commonroad"
    other = load_config(None, ["data.source=commonroad", f"data.raw={args.commonroad}", f"data.root={root}"])
    return transfer_dataset(config, other)


def run_one(data: str, model: str, seed: int, args) -> dict:
    """Train (or resume, or skip) one run and evaluate its best checkpoint; returns its ``result.json``."""
    run = Path(args.out) / "accuracy" / data / model / f"seed{seed}"
    done = run / "result.json"
    config = run_config(data, model, seed, args)
    if done.is_file() and is_finished(config, run) and not args.reevaluate:
        print(f"{model} seed {seed}: finished, skipped ({done})")
        return json.loads(done.read_text())
    p = protocol(config)
    summary, curve = fit_run(config, run, f"{model} seed {seed}")
    net = run_model(config, run)
    start = time.perf_counter()
    test = dataset_from_config(config, "test", log=False)
    result = {
        "model": model,
        "seed": seed,
        "epochs": summary["epochs"],
        "minutes": summary["minutes"],
        "curve": curve,
        "test": evaluate(net, test, p),
    }
    cross = commonroad_set(config, args)
    if cross is not None:
        result["commonroad"] = evaluate(net, cross, p)
    result["evaluation_seconds"] = time.perf_counter() - start
    done.parent.mkdir(parents=True, exist_ok=True)
    done.write_text(json.dumps(result, indent=2))
    return result


def finished_runs(data: str, args) -> tuple[dict[str, list[dict]], list[str]]:
    """The evaluated runs of the table's rows, and those left out: trained under settings other than the row's
    today (:func:`~swift_pyg.train.runs.config_changes`), each named with the settings that differ."""
    runs, stale = {}, []
    for model in MODELS:
        for path in sorted((Path(args.out) / "accuracy" / data / model).glob("seed*/result.json")):
            result = json.loads(path.read_text())
            changed = config_changes(run_config(data, model, result["seed"], args), path.parent)
            if changed:
                stale.append(f"{path.parent} ({', '.join(changed)})")
            else:
                runs.setdefault(model, []).append({**result, "stopped_by": stopped_by(path.parent)})
    return runs, stale


def _stat(mean_and_spread: tuple[float, float], seeds: int) -> str:
    mean, spread = mean_and_spread
    return f"{mean:.2f}" + (f" ± {spread:.2f}" if seeds > 1 else "")


def _cell(values: list[float]) -> str:
    return _stat(mean_spread(values), len(values))


def graph_summary(metrics: list[dict]) -> dict:
    """The interaction graph's statistics (evaluate's ``graph``), mean and spread over the seeds evaluated with
    them (``graph_seeds``: runs evaluated before evaluate reported the graph, and since deleted, lack them);
    {} where none has them."""
    graphs = [m["graph"] for m in metrics if "graph" in m]
    if not graphs:
        return {}
    return {"graph": {f: mean_spread([g[f] for g in graphs]) for f in GRAPH_FIELDS}, "graph_seeds": len(graphs)}


def summarise(runs: dict[str, list[dict]]) -> dict:
    """Per model: seeds, epochs, minutes, and the mean and spread of every metric (test, per regime, CommonRoad)."""
    table = {}
    for model, results in runs.items():
        entry = {
            "seeds": [r["seed"] for r in results],
            "epochs": [r["epochs"] for r in results],
            "minutes": [r["minutes"] for r in results],
            "stopped_by": [r["stopped_by"] for r in results],
        }
        for where in ("test", "commonroad"):
            if all(where in r for r in results):
                groups = {"overall": [r[where] for r in results]}
                for regime in results[0][where].get("per_regime", {}):
                    if all(regime in r[where].get("per_regime", {}) for r in results):
                        groups[regime] = [r[where]["per_regime"][regime] for r in results]
                entry[where] = {
                    group: {
                        "n_windows": metrics[0]["n_windows"],
                        "rmse": [mean_spread([m["rmse"][i] for m in metrics]) for i in range(len(metrics[0]["rmse"]))],
                        "min_ade": mean_spread([m["min_ade"] for m in metrics]),
                        "min_fde": mean_spread([m["min_fde"] for m in metrics]),
                        **graph_summary(metrics),
                    }
                    for group, metrics in groups.items()
                }
        table[model] = entry
    return table


def time_to_accuracy(runs: dict[str, list[dict]]) -> dict | None:
    """The training minutes at which each run of the :data:`HEADLINE` rows first reaches the LSTM's best
    validation RMSE at 5 s (mean over the LSTM's seeds): ``{model: {"seed<k>": minutes or None}}`` (None: it
    never does); None without LSTM runs."""
    if not runs.get("lstm"):
        return None
    target = sum(min(c["val_rmse_5s"] for c in r["curve"]) for r in runs["lstm"]) / len(runs["lstm"])
    reached = {}
    for model in (m for m in HEADLINE if runs.get(m)):
        hits = {
            f"seed{r['seed']}": [c["minutes"] for c in r["curve"] if c["val_rmse_5s"] <= target] for r in runs[model]
        }
        reached[model] = {seed: h[0] if h else None for seed, h in hits.items()}
    return {"lstm_best_val_rmse_5s": target, "minutes": reached}


def ratios(table: dict) -> dict:
    """Each :data:`HEADLINE` row's test RMSE at 5 s over the LSTM's and constant velocity's, overall and per
    regime: ``{model: {baseline: {group: ratio}}}``."""
    out = {}
    for model in (m for m in HEADLINE if m in table):
        ours = table[model]["test"]
        out[model] = {}
        for other in ("lstm", "constant_velocity"):
            theirs = table.get(other, {}).get("test", {})
            out[model][other] = {
                g: ours[g]["rmse"][AT_5S][0] / theirs[g]["rmse"][AT_5S][0] for g in ours if g in theirs
            }
    return out


def against_swift(table: dict) -> dict:
    """Every other SWIFT row (ablations, training choices) against full SWIFT at 5 s on the test split: its RMSE,
    the difference and whether it exceeds SWIFT's seed-to-seed spread (half the range)."""
    if "swift" not in table:
        return {}
    mean, spread = table["swift"]["test"]["overall"]["rmse"][AT_5S]
    out = {}
    for model, e in table.items():
        if model.startswith("swift_"):
            value = e["test"]["overall"]["rmse"][AT_5S][0]
            out[model] = {"rmse_5s": value, "swift": mean, "swift_spread": spread, "worse_by": value - mean,
                          "beyond_spread": value - mean > spread}  # fmt: skip
    return out


def at_equal_epochs(runs: dict[str, list[dict]]) -> dict:
    """The SWIFT rows' best validation RMSE at 5 s within the same number of epochs, the fewest any of their runs
    trained (mean and spread over seeds): under a wall-clock cap, runs on machines of different pace train
    different epochs, and this compares them at equal training instead. {} without SWIFT learning curves."""
    rows = {m: [r["curve"] for r in results if r["curve"]] for m, results in runs.items() if m.startswith("swift")}
    rows = {m: curves for m, curves in rows.items() if curves}
    if not rows:
        return {}
    epoch = min(len(c) for curves in rows.values() for c in curves)
    best = {m: [min(e["val_rmse_5s"] for e in c[:epoch]) for c in curves] for m, curves in rows.items()}
    return {"epoch": epoch, "best_val_rmse_5s": {m: mean_spread(v) for m, v in best.items()},
            "seeds": {m: len(v) for m, v in best.items()}}  # fmt: skip


def markdown(data: str, table: dict, ratio: dict, tta: dict | None, versus: dict, equal: dict) -> str:
    horizons = [f"{h:g} s" for h in HIGHWAY.rmse_horizons]
    rows = []
    for model, e in table.items():
        t = e["test"]["overall"]
        pace = [m / n for m, n in zip(e["minutes"], e["epochs"]) if n]
        rows.append(
            [
                model,
                len(e["seeds"]),
                _cell(e["epochs"]),
                _cell(e["minutes"]),
                _cell(pace) if pace else "-",
                ", ".join(e["stopped_by"]),
            ]
            + [_stat(t["rmse"][i], len(e["seeds"])) for i in range(len(horizons))]
            + [f"{t['min_ade'][0]:.2f}", f"{t['min_fde'][0]:.2f}"]
        )
    parts = [
        f"Test split of `{data}`, RMSE (m) of the most probable mode, mean ± half the range over seeds; min/epoch is "
        "each run's training minutes per epoch, the pace of the machine it ran on (under a wall-clock cap, a slower "
        "machine trains fewer epochs).",
        markdown_table(
            ["model", "seeds", "epochs", "minutes", "min/epoch", "stopped by", *horizons, "minADE", "minFDE"], rows
        ),
    ]
    groups = sorted({g for e in table.values() for g in e["test"]} - {"overall"})
    if groups:
        windows = {g: e["test"][g]["n_windows"] for e in table.values() for g in e["test"]}
        header = ["model"] + [f"{g} ({windows[g]})" for g in groups]
        regime_rows = [
            [model] + [_stat(e["test"][g]["rmse"][AT_5S], len(e["seeds"])) if g in e["test"] else "–" for g in groups]
            for model, e in table.items()
        ]
        parts += ["RMSE at 5 s per flow regime (test windows in brackets).", markdown_table(header, regime_rows)]
    graphs = {model: e["test"]["overall"] for model, e in table.items() if "graph" in e["test"]["overall"]}
    if graphs:
        rows = [
            [model, t["graph_seeds"], *(_stat(t["graph"][f], t["graph_seeds"]) for f in GRAPH_FIELDS)]
            for model, t in graphs.items()
        ]
        parts += ["The interaction graph on the test split (self-loops left out; precision and recall against E_op; "
                  "the Flow Regime Encoder's mean alpha, beta, gamma, or the fixed values without it).",
                  markdown_table(["model", "seeds", *GRAPH_FIELDS], rows)]  # fmt: skip
    if any("commonroad" in e for e in table.values()):
        cr_rows = [
            [model] + [_stat(e["commonroad"]["overall"]["rmse"][i], len(e["seeds"])) for i in range(len(horizons))]
            for model, e in table.items()
            if "commonroad" in e
        ]
        parts += ["Every window of the CommonRoad US-101 scenes (cut as the training data).",
                  markdown_table(["model", *horizons], cr_rows)]  # fmt: skip
    lines = [
        f"- {m} / {o} at 5 s: " + ", ".join(f"{g} {v:.3f}" for g, v in r.items())
        for m, others in ratio.items()
        for o, r in others.items()
        if r
    ]
    if lines:
        parts.append("\n".join(lines))
    if versus:
        seeds = len(table["swift"]["seeds"])
        lines = [
            f"- {m}: {v['rmse_5s']:.2f} m at 5 s, {v['worse_by']:+.2f} m against SWIFT's {v['swift']:.2f} "
            + (f"(spread ± {v['swift_spread']:.2f} over {seeds} seeds: " if seeds > 1 else "(one SWIFT seed: ")
            + ("worse beyond the spread)" if v["beyond_spread"] else "not worse beyond the spread)")
            for m, v in versus.items()
        ]
        parts.append("\n".join(lines))
    if equal:
        best = ", ".join(f"{m} {_stat(v, equal['seeds'][m])}" for m, v in equal["best_val_rmse_5s"].items())
        parts.append(
            f"- Best validation RMSE at 5 s within {equal['epoch']} epochs (the fewest of any SWIFT run): {best}"
        )
    if tta is not None:
        lines = [
            f"- Time to accuracy: {m} reaches the LSTM's best validation RMSE at 5 s "
            f"({tta['lstm_best_val_rmse_5s']:.2f} m) after "
            + ", ".join(f"{k}: {'never' if v is None else f'{v:.1f} min'}" for k, v in seeds.items())
            + " of training."
            for m, seeds in tta["minutes"].items()
        ]
        parts.append("\n".join(lines))
    return "\n\n".join(parts)


def plot_curves(runs: dict[str, list[dict]], path: Path, title: str) -> None:
    plt = pyplot()
    fig, axes = plt.subplots(1, 2, figsize=(12, 4.5), sharey=True)
    for model, results in runs.items():
        for r in results:
            if not r["curve"]:
                continue
            epochs = [c["epoch"] for c in r["curve"]]
            minutes = [c["minutes"] for c in r["curve"]]
            rmse = [c["val_rmse_5s"] for c in r["curve"]]
            label = f"{model} (seed {r['seed']})"
            line = axes[0].plot(epochs, rmse, marker=".", label=label)[0]
            axes[1].plot(minutes, rmse, marker=".", color=line.get_color())
    if "constant_velocity" in runs:
        cv = runs["constant_velocity"][0]["test"]["rmse"][AT_5S]
        for ax in axes:
            ax.axhline(cv, color="grey", linestyle="--", label="constant velocity (test)")
    axes[0].set(xlabel="epoch", ylabel="validation RMSE at 5 s (m)", title=title)
    axes[1].set(xlabel="training minutes (2-core CPU)")
    axes[0].legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


def main():
    p = parser(__doc__)
    p.add_argument("--data", choices=sorted(DATA), default="sim")
    p.add_argument("--models", default=",".join(MODELS), help=f"comma-separated, of {', '.join(MODELS)}")
    p.add_argument(
        "--seeds", default=None, help="comma-separated seeds for every selected model (default: each model's)"
    )
    add_cap_arguments(p)
    p.add_argument(
        "--commonroad", default=str(SHARED / "commonroad" / "US101"), help="CommonRoad scenes to evaluate on"
    )
    p.add_argument("--table-only", action="store_true", help="train nothing: the table of the finished runs")
    p.add_argument("--reevaluate", action="store_true", help="evaluate finished runs again (their best checkpoint)")
    args = p.parse_args()
    models = selected(p, args.models, MODELS, "models")
    if args.quick:
        args.out = str(Path(args.out) / "quick")
    if not args.table_only:
        for model in models:
            seeds = MODELS[model].seeds if args.seeds is None else [int(s) for s in args.seeds.split(",")]
            for seed in seeds:
                run_one(args.data, model, seed, args)
    folder = Path(args.out) / "accuracy" / args.data
    runs, stale = finished_runs(args.data, args)
    for run in stale:
        print(f"left out of the table, trained under other settings: {run}")
    if not runs:
        p.error(f"no finished runs in {folder}")
    table, tta = summarise(runs), time_to_accuracy(runs)
    ratio, versus, equal = ratios(table), against_swift(table), at_equal_epochs(runs)
    text = markdown(args.data, table, ratio, tta, versus, equal)
    print(text)
    plot_curves(runs, Path(args.out) / f"accuracy_{args.data}.png", f"accuracy benchmark, {args.data}")
    config = run_config(args.data, "swift", 0, args)
    result = {
        "data": args.data,
        "data_config": {"file": DATA[args.data]["config"], "data": config["data"], "protocol": config["protocol"]},
        "caps": {"max_minutes": args.max_minutes, "max_epochs": args.max_epochs, "patience": args.patience},
        "quick": args.quick,
        "table": table,
        "ratios_at_5s": ratio,
        "time_to_accuracy": tta,
        "against_swift": versus,
        "at_equal_epochs": equal,
        "runs": runs,
        "left_out": stale,
    }
    write(f"accuracy_{args.data}.py", args.out, result, text)
    print(f"wrote {Path(args.out) / f'accuracy_{args.data}.png'}")


if __name__ == "__main__":
    main()
