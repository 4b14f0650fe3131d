"""The ``swift-pyg`` command line: ``simulate``, ``prepare``, ``train``, ``evaluate``, ``predict``, ``plot``,
``report``, ``experiment``, ``demo``.

Parsing lives here; every command calls a workflow of the library (:mod:`swift_pyg.train.workflows`,
:mod:`swift_pyg.train.demo`, :mod:`swift_pyg.reports`, :mod:`swift_pyg.experiments`), and the errors those
raise are printed as ``swift-pyg: error: ...`` with exit status 1. Commands that read a dataset take
``--config`` and ``key.sub=value`` overrides of a run configuration (:mod:`swift_pyg.train.config`), so that
``prepare`` builds the cache that ``train``, ``evaluate`` and ``report`` read.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

from .data import DATASETS, write_ngsim_raw
from .data.scene import SceneError
from .data.splits import READ_SPLITS, SPLITS
from .data.transforms import NOISE_UNIT_M
from .edges import RADIUS_M
from .experiments import EXPERIMENTS
from .sim import LaneDrop, OnRamp, Road, SimConfig, simulate
from .sim.calibration import CALIBRATIONS, load_calibration
from .viz import plot_space_time


def cmd_simulate(args):
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    road = Road(
        length=args.length,
        lanes=args.lanes,
        on_ramp=None if args.ramp_demand <= 0 else OnRamp(demand=args.ramp_demand),
        lane_drop=None if args.lane_drop is None else LaneDrop(args.lane_drop),
    )
    fitted = None if args.calibration is None else load_calibration(args.calibration)
    for demand in args.demand:
        config = SimConfig(road=road, demand=demand, minutes=args.minutes, car_following=args.car_following or "idm",
                           seed=args.seed)  # fmt: skip
        if fitted is not None:
            config = fitted.apply(config, args.car_following)
        start = time.perf_counter()
        result = simulate(config, progress=True)
        name = out / f"sim-demand{demand:g}-seed{args.seed}"
        write_ngsim_raw(name.with_suffix(".txt"), result.columns)
        name.with_suffix(".json").write_text(json.dumps(result.summary, indent=2))
        plot_space_time(result.columns, name.with_suffix(".png"), title=f"{demand:g} veh/h, {config.car_following}")
        s = result.summary
        print(
            f"{name.with_suffix('.txt')}: {s['vehicles_recorded']} vehicles, {s['vehicle_steps']} vehicle-steps, "
            f"mean speed {s['mean_speed']:.1f} m/s, {s['still_queued']} still queued at the entrance "
            f"({time.perf_counter() - start:.1f} s)"
        )


def cmd_calibrate(args):
    from .data.calibration import calibrate

    ngsim = sorted(Path(args.ngsim).glob("*.txt")) if args.ngsim else []
    commonroad = sorted(Path(args.commonroad).glob("*.xml")) if args.commonroad else []
    if not ngsim:
        raise SystemExit(f"swift-pyg calibrate: no raw NGSIM .txt files in {args.ngsim!r}")
    flags = {"ngsim": args.ngsim, "commonroad": args.commonroad, "model": args.model, "smooth": args.smooth,
             "min-rows": args.min_rows, "minutes": args.minutes, "out": args.out}  # fmt: skip
    command = "swift-pyg calibrate " + " ".join(f"--{k} {v}" for k, v in flags.items() if v is not None)
    command += " --noise" if args.noise else ""
    fitted = calibrate(
        ngsim, commonroad, args.model, args.smooth, args.min_rows, args.minutes, args.noise, command=command
    )
    fitted.save(args.out)
    fit = fitted.source["fit"]
    print(f"{args.out}: {args.model} fitted to {fit['vehicles']} vehicles ({fit['rows']} observations, median "
          f"acceleration RMSE {fit['rmse_median']:.2f} m/s^2); MOBIL threshold {fitted.lane_change_threshold:.3f} "
          f"m/s^2 for {fitted.source['lane_changes']['per_vehicle_km']:.2f} lane changes per vehicle-km")  # fmt: skip
    for name, (p10, p50, p90) in fit["percentiles_10_50_90"].items():
        print(f"  {name:6s} 10% {p10:7.3f}   median {p50:7.3f}   90% {p90:7.3f}")
    ou = fitted.source["residuals"]["ornstein_uhlenbeck"]
    print(f"  driver noise (Ornstein-Uhlenbeck) sigma {ou['sigma']:.3f} m/s^2, tau {ou['tau']:.3f} s, residual "
          f"autocorrelation {ou['autocorrelation']:.3f} at {ou['window']} frames: "
          f"{'drivers take it' if fitted.acceleration_noise else 'not used (--noise uses it)'}")  # fmt: skip


def _data_config(args, source: str | None) -> dict:
    """The run configuration of a dataset command: ``--config``, then its flags, then the overrides."""
    from .train.config import load_config

    flags = {
        "data.source": source,
        "data.raw": args.raw,
        "data.root": args.root,
        "seed": args.seed,
        "data.options.minutes": getattr(args, "minutes", None),
    }
    return load_config(args.config, [*(f"{k}={v}" for k, v in flags.items() if v is not None), *args.overrides])


def cmd_prepare(args):
    from .train.datasets import dataset_from_config

    config = _data_config(args, args.kind)
    for split in SPLITS:
        dataset = dataset_from_config(config, split)
        print(f"{split}: {len(dataset)} windows in {dataset.processed_dir}")
    print(json.dumps(dataset.report, indent=2))


def cmd_report(args):
    from .flow.report import PUBLISHED_SHARES
    from .reports import write_graph_report, write_regime_report
    from .train.config import graph_spec, regime_model
    from .train.datasets import dataset_from_config

    config = _data_config(args, args.data)
    dataset = dataset_from_config(config, args.split)
    title = f"{config['data']['source']} {args.split}"
    if args.kind == "regimes":
        source = config["data"]["source"]
        write_regime_report(dataset, args.out, title, regime_model(config), published=PUBLISHED_SHARES.get(source))
        print(f"wrote {Path(args.out) / 'regime_report.json'}, .md and .png")
        return
    write_graph_report(
        dataset,
        args.out,
        graph_spec(config),
        title,
        max_scenes=args.max_scenes,
        radius=args.radius_graph,
        k=args.knn,
        seed=config["seed"],
    )
    print(f"wrote {Path(args.out) / 'graph_report.json'}, .md and .png")


def _flag_overrides(args) -> list[str]:
    flags = {"trainer.devices": args.devices, "trainer.max_epochs": args.epochs, "trainer.max_time": args.max_time}
    return [*args.overrides, *(f"{k}={v}" for k, v in flags.items() if v is not None)]


def cmd_train(args):
    from .train.config import load_config
    from .train.fit import train

    config = load_config(args.config, _flag_overrides(args))
    start = time.perf_counter()
    summary = train(config, args.out, resume=args.resume)
    print(
        f"trained {summary['epochs']} epochs ({summary['global_step']} steps) in "
        f"{time.perf_counter() - start:.0f} s; checkpoint {summary['checkpoint']}"
    )
    print("test: " + ", ".join(f"{k.removeprefix('test_')} {v:.3f}" for k, v in summary["test"].items()))


def cmd_evaluate(args):
    from .train.workflows import evaluate_checkpoint

    evaluate_checkpoint(args.checkpoint, args.config, args.overrides, args.split, args.out)


def cmd_predict(args):
    from .train.workflows import model_or_constant_velocity, scene_of, write_prediction

    model, _, config = model_or_constant_velocity(args.checkpoint, args.config, args.overrides)
    write_prediction(model, scene_of(args.scene, config, args.split, args.index), args.out)


def _labelled(checkpoint: str | None) -> tuple[str | None, str | None]:
    """``LABEL=PATH`` -> (label, path); a plain path (or ``None``) -> (None, path)."""
    if checkpoint and "=" in checkpoint and not Path(checkpoint).exists():
        label, path = checkpoint.split("=", 1)
        return label, path
    return None, checkpoint


def cmd_plot(args):
    from .train.workflows import model_or_constant_velocity, plot_by_regime, plot_scene, scene_of

    checkpoints = args.checkpoint or [None]
    if args.per_regime:
        from .train.datasets import dataset_from_config

        labels, checkpoints = zip(*map(_labelled, checkpoints))
        loaded = [model_or_constant_velocity(c, args.config, args.overrides) for c in checkpoints]
        names = [
            label or (Path(c).parent.parent.name if c else name)
            for label, c, (_, name, _) in zip(labels, checkpoints, loaded)
        ]
        if len(set(names)) < len(names):
            names = [f"{i}: {n}" for i, n in enumerate(names)]
        dataset = dataset_from_config(loaded[0][2], args.split, log=False)
        chosen = plot_by_regime({n: m for n, (m, _, _) in zip(names, loaded)}, dataset, args.out)
        print(f"wrote {args.out} ({', '.join(names)}): {', '.join(f'{r} scene {i}' for r, i in chosen.items())}")
        return
    if len(checkpoints) > 1:
        raise ValueError("several --checkpoint: side by side with --per-regime")
    model, name, config = model_or_constant_velocity(checkpoints[0], args.config, args.overrides)
    plot_scene(
        model,
        scene_of(args.scene, config, args.split, args.index),
        args.out,
        title=f"{name}: {args.scene or f'{args.split} scene {args.index}'}",
    )
    print(f"wrote {args.out}")


def cmd_demo(args):
    from .train.demo import run_demo

    run_demo(
        args.out,
        args.minutes,
        args.swift_minutes,
        args.lstm_minutes,
        args.epochs,
        args.graph_scenes,
        args.seed,
        args.overrides,
    )


def _locations(specs: list[str] | None) -> dict | None:
    """``NAME=KEY=VALUE`` options (repeated per override) -> name -> overrides."""
    if not specs:
        return None
    out: dict = {}
    for spec in specs:
        name, _, override = spec.partition("=")
        if not name or "=" not in override:
            raise ValueError(f"--location {spec!r}: expected NAME=KEY=VALUE, e.g. i80=data.raw=/data/ngsim/i80")
        out.setdefault(name, []).append(override)
    return out


def cmd_experiment(args):
    from .experiments.runner import Plan, describe, run_experiment

    plan = Plan(
        args.config or ["configs/sim.yaml"],
        args.overrides,
        args.out,
        _locations(args.location),
        args.models_dir,
        args.max_minutes,
        args.max_epochs,
        args.patience,
        args.quick,
        args.noise_unit,
    )
    cells = None if args.cells is None else [int(i) for i in args.cells.split(",")]
    if args.plan:
        print("\n".join(describe(args.name, plan, cells)))
        return
    grid = dict(step=args.step, threshold=args.threshold, max_per_regime=args.max_scenes, tolerance=args.tolerance)
    result = run_experiment(args.name, plan, cells, **(grid if args.name == "flowadapt" else {}))
    print(Path(args.out, f"{result.get('report', args.name)}.md").read_text())


def _dataset_args(p, positional: str | None = None):
    names = ", ".join(f"{name}: {kind.help}" for name, kind in DATASETS.items())
    if positional:
        p.add_argument(
            positional,
            nargs="?",
            choices=sorted(DATASETS),
            default=None,
            help=f"the dataset (default: the configuration's data.source); {names}",
        )
    p.add_argument("--config", action="append", default=None, help="run configuration(s) (YAML) to start from")
    p.add_argument("--raw", default=None, help="folder of raw files (data.raw)")
    roots = ("--root", "--out") if positional else ("--root",)  # prepare: its output is the dataset folder
    p.add_argument(*roots, default=None, dest="root", help="dataset folder, the processed cache (data.root)")
    p.add_argument("--minutes", type=float, default=None, help="simulated minutes per scenario (sim, sumo)")
    p.add_argument("--seed", type=int, default=None, help="split (and simulation) seed")
    p.add_argument(
        "overrides",
        nargs="*",
        help="key.sub=value pairs, e.g. protocol=nuscenes graph.varphi=2 "
        "data.window.neighbour_range=100 data.options.version=v1.0-mini",
    )


def build_parser() -> argparse.ArgumentParser:
    from .train.config import add_cap_arguments

    parser = argparse.ArgumentParser(prog="swift-pyg", description=__doc__.split("\n\n")[0])
    sub = parser.add_subparsers(dest="command", required=True)

    p = sub.add_parser("simulate", help="run the built-in traffic simulator and write NGSIM raw files")
    p.add_argument("--demand", type=float, nargs="+", default=[3000.0], help="upstream inflow(s) (veh/h)")
    p.add_argument("--minutes", type=float, default=10.0)
    p.add_argument("--out", required=True, help="output folder")
    p.add_argument("--lanes", type=int, default=3)
    p.add_argument("--length", type=float, default=2000.0, help="road length (m)")
    p.add_argument("--ramp-demand", type=float, default=600.0, help="on-ramp inflow (veh/h); 0: no ramp")
    p.add_argument("--lane-drop", type=float, default=None, help="position of a lane drop (m)")
    p.add_argument("--car-following", choices=("idm", "ovm"), default=None, help="default: idm, or the calibration's")
    p.add_argument(
        "--calibration",
        default=None,
        help=f"drivers fitted to real data: {', '.join(sorted(CALIBRATIONS))} (shipped) or a swift-pyg calibrate file",
    )
    p.add_argument("--seed", type=int, default=0)
    p.set_defaults(func=cmd_simulate)

    p = sub.add_parser(
        "calibrate", help="fit the simulator's drivers (car-following, lane changes) to real trajectories"
    )
    p.add_argument("--ngsim", required=True, help="folder of raw NGSIM .txt files")
    p.add_argument("--commonroad", default=None, help="folder of CommonRoad scenario .xml files (complete scenes)")
    p.add_argument("--model", choices=("idm", "ovm"), default="idm")
    p.add_argument("--smooth", type=float, default=1.0, help="seconds over which speeds are averaged")
    p.add_argument("--min-rows", type=int, default=50, help="observations a vehicle needs to be fitted")
    p.add_argument("--minutes", type=float, default=3.0, help="simulated minutes per lane-change threshold tried")
    p.add_argument("--noise", action="store_true", help="drivers take the noise fitted to the residuals")
    p.add_argument("--out", required=True, help="the calibration file to write (JSON)")
    p.set_defaults(func=cmd_calibrate)

    p = sub.add_parser(
        "prepare",
        help="build (and cache) a dataset with regime labels and E_op, the cache that "
        "train / evaluate / report read, with a report of what was kept",
    )
    _dataset_args(p, "kind")
    p.set_defaults(func=cmd_prepare)

    p = sub.add_parser("train", help="train a model from a YAML configuration (Lightning; CPU or CUDA, DDP)")
    p.add_argument("--config", action="append", default=None,
                   help="YAML file(s), merged in order (configs/*.yaml, then configs/models/*.yaml)")  # fmt: skip
    p.add_argument("--out", required=True, help="run folder: checkpoints, CSV logs, config.yaml, test.json")
    p.add_argument("--resume", action="store_true", help="continue the run in --out from its last checkpoint")
    p.add_argument("--devices", type=int, default=None, help="processes (DDP) or GPUs; trainer.devices")
    p.add_argument("--epochs", type=int, default=None, help="trainer.max_epochs")
    p.add_argument("--max-time", default=None, help="trainer.max_time, DD:HH:MM:SS")
    p.add_argument("overrides", nargs="*", help="key.sub=value pairs overriding the configuration")
    p.set_defaults(func=cmd_train)

    p = sub.add_parser("evaluate", help="metrics of a checkpoint (and constant velocity), overall and per regime")
    p.add_argument("--checkpoint", required=True)
    p.add_argument("--config", action="append", default=None,
                   help="default: the configuration saved in the checkpoint")  # fmt: skip
    p.add_argument("--split", choices=READ_SPLITS, default="test")
    p.add_argument("--out", default=None, help="folder for metrics.json / metrics.md")
    p.add_argument("overrides", nargs="*", help="key.sub=value pairs (e.g. data.root=...)")
    p.set_defaults(func=cmd_evaluate)

    for name, helptext in (
        ("predict", "K trajectories with probabilities of every agent of a scene, as JSON"),
        ("plot", "PNG of a scene: history, ground truth, the K modes, the interaction graph"),
    ):
        p = sub.add_parser(name, help=helptext)
        if name == "predict":
            p.add_argument("--checkpoint", default=None, help="a training checkpoint (default: constant velocity)")
        else:
            p.add_argument("--checkpoint", action="append", default=None,
                           help="a training checkpoint (default: constant velocity); several side by side "
                           "with --per-regime (SWIFT against SWIFT*), each labelled as LABEL=PATH or by its "
                           "run folder")  # fmt: skip
            p.add_argument("--per-regime", action="store_true",
                           help="a scene of each flow regime (the busiest) per row, models side by side")  # fmt: skip
        p.add_argument("--config", action="append", default=None,
                       help="without --checkpoint: the dataset's configuration(s)")  # fmt: skip
        p.add_argument("--scene", default=None, help="scene file (.json of Scene fields, or a saved Data .pt)")
        p.add_argument(
            "--split",
            choices=READ_SPLITS,
            default="test",
            help="without --scene: a scene of the checkpoint's (or --config's) dataset",
        )
        p.add_argument("--index", type=int, default=0)
        p.add_argument("--out", default=None if name == "predict" else "prediction.png")
        p.add_argument("overrides", nargs="*", help="key.sub=value pairs (e.g. data.source=commonroad data.raw=DIR)")
        p.set_defaults(func=cmd_predict if name == "predict" else cmd_plot)

    p = sub.add_parser(
        "report",
        help="reports over a dataset: 'graphs' (small-world metrics of E_op vs "
        "baselines), 'regimes' (shares of the flow regimes)",
    )
    p.add_argument("kind", choices=("graphs", "regimes"))
    p.add_argument("--data", choices=sorted(DATASETS), default=None, help="the dataset (data.source)")
    p.add_argument("--split", choices=READ_SPLITS, default="test")
    p.add_argument("--out", required=True)
    p.add_argument("--max-scenes", type=int, default=None)
    p.add_argument("--radius-graph", type=float, default=RADIUS_M, help="radius of the baseline radius graph (m)")
    p.add_argument("--knn", type=int, default=3, help="k of the baseline k-NN graph")
    _dataset_args(p)
    p.set_defaults(func=cmd_report)

    p = sub.add_parser(
        "experiment",
        help="a table of the paper's experiments: train its cells (resumable, each under the same caps), "
        "evaluate them, write the table beside the published one",
    )
    p.add_argument("name", choices=sorted(EXPERIMENTS))
    p.add_argument("--config", action="append", default=None,
                   help="the dataset's configuration(s) (default configs/sim.yaml)")  # fmt: skip
    p.add_argument("--out", default="runs/experiments", help="runs, datasets and tables (shared by experiments)")
    p.add_argument("--models-dir", default="configs/models", help="the model files cells name")
    p.add_argument("--location", action="append", default=None, metavar="NAME=KEY=VALUE",
                   help="cross_location: an override of a location, repeated per override "
                   "(default: the simulator's on_ramp and lane_drop layouts)")  # fmt: skip
    p.add_argument("--cells", default=None, help="comma-separated indices of the cells to run (see --plan)")
    p.add_argument("--plan", action="store_true", help="list the cells and their run folders; train nothing")
    p.add_argument("--quick", action="store_true", help="a small SWIFT, two one-minute epochs, little simulated data")
    add_cap_arguments(p)
    p.add_argument("--step", type=float, default=0.2, help="flowadapt: grid step over [0.1, 0.9] (the paper: 0.1)")
    p.add_argument("--threshold", type=float, default=0.6, help="flowadapt: regime confidence of the scenes")
    p.add_argument("--max-scenes", type=int, default=300, help="flowadapt: confident scenes per regime at most")
    p.add_argument(
        "--noise-unit",
        type=float,
        default=NOISE_UNIT_M,
        help="metres of noise (standard deviation) per unit of rho (robustness, structural_priors)",
    )
    p.add_argument("--tolerance", type=float, default=0.01, help="flowadapt: relative error of the optimal ranges")
    p.add_argument("overrides", nargs="*", help="key.sub=value pairs of every run (e.g. data.options.minutes=8)")
    p.set_defaults(func=cmd_experiment)

    p = sub.add_parser("demo", help="the main job on the built-in simulator's traffic: train, evaluate, report")
    p.add_argument("--out", default="demo_output")
    p.add_argument("--minutes", type=float, default=3.0, help="simulated minutes per regime")
    p.add_argument("--swift-minutes", type=float, default=3.0, help="training time of SWIFT (min)")
    p.add_argument("--lstm-minutes", type=float, default=1.0, help="training time of the LSTM baseline (min)")
    p.add_argument("--epochs", type=int, default=8, help="epochs the learning-rate schedule spans")
    p.add_argument("--graph-scenes", type=int, default=300, help="scenes in the graph report")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("overrides", nargs="*", help="key.sub=value pairs of the runs (e.g. data.window.stride_sec=2)")
    p.set_defaults(func=cmd_demo)
    return parser


def main(argv=None):
    parser = build_parser()
    # Overrides may follow options, after an optional positional (prepare's kind, report's kind) took its
    # chance to match them: argparse leaves those over, and they are the command's overrides.
    args, extra = parser.parse_known_args(argv)
    stray = [token for token in extra if token.startswith("-") or "=" not in token]
    if stray or (extra and not hasattr(args, "overrides")):
        parser.error(f"unrecognized arguments: {' '.join(stray or extra)}")
    if extra:
        args.overrides = [*args.overrides, *extra]
    if getattr(args, "raw", None) is not None and not Path(args.raw).is_dir():
        sys.exit(f"swift-pyg: error: --raw {args.raw}: no such folder")
    try:
        args.func(args)
    except (ValueError, FileNotFoundError, FileExistsError, SceneError) as error:  # ConfigError is a ValueError
        sys.exit(f"swift-pyg: error: {error}")


if __name__ == "__main__":
    main()
