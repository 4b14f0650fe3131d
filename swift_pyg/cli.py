"""The ``swift-pyg`` command line: ``simulate``, ``calibrate``, ``prepare``, ``train``, ``evaluate``, ``predict``,
``plot``, ``config``, ``inspect``, ``report``, ``experiment``, ``demo``.

This module parses and calls, nothing else: every command is a workflow of :mod:`swift_pyg.workflows` (or
:mod:`swift_pyg.experiments`, :mod:`swift_pyg.checkpoint`), and the errors those raise are printed as
``swift-pyg: error: ...`` with exit status 1. It imports nothing of the package up front: ``swift-pyg --help``
lists the commands without importing torch, and a command's parser imports only what its options name. Commands
that read a dataset take ``--config`` and ``key.sub=value`` overrides of a run configuration
(:mod:`swift_pyg.config`), so that ``prepare`` builds the cache that ``train``, ``evaluate`` and ``report`` read.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

from . import __version__


def cmd_simulate(args):
    from . import workflows
    from .sim import LaneDrop, OnRamp, Road

    road = Road(
        length=args.length,
        lanes=args.lanes,
        on_ramp=None if args.ramp_demand <= 0 else OnRamp(demand=args.ramp_demand),
        lane_drop=None if args.lane_drop is None else LaneDrop(args.lane_drop),
    )
    workflows.simulate_to_ngsim(args.out, args.demand, args.minutes, road, args.car_following, args.drivers, args.seed)


def cmd_calibrate(args):
    from . import workflows

    flags = {"ngsim": args.ngsim, "commonroad": args.commonroad, "model": args.model, "smooth": args.smooth,
             "min-rows": args.min_rows, "minutes": args.minutes, "out": args.out}  # fmt: skip
    command = "swift-pyg calibrate " + " ".join(f"--{k} {v}" for k, v in flags.items() if v is not None)
    switches = {"noise": args.noise, "human": args.human, "regime-lane-changes": args.regime_lane_changes}
    command += "".join(f" --{name}" for name, on in switches.items() if on)
    options = dict(model=args.model, smooth_s=args.smooth, min_rows=args.min_rows, minutes=args.minutes,
                   noise=args.noise, human=args.human, regime_lane_changes=args.regime_lane_changes,
                   command=command)  # fmt: skip
    workflows.calibrate_drivers(args.ngsim, args.out, args.commonroad, **options)


def _data_config(args, source: str | None) -> dict:
    """The run configuration of a dataset command: ``--config``, then its flags, then the overrides."""
    from . import workflows

    flags = {"data.source": source, "data.raw": args.raw, "data.root": args.root, "seed": args.seed,
             "data.options.minutes": args.minutes}  # fmt: skip
    return workflows.dataset_config(args.config, args.overrides, **flags)


def cmd_prepare(args):
    from . import workflows
    from .data import DATASETS

    if args.kind is not None and "=" in args.kind:  # no dataset named: the first override took its place
        args.overrides, args.kind = [args.kind, *args.overrides], None
    if args.kind is not None and args.kind not in DATASETS:
        raise ValueError(f"prepare: unknown dataset {args.kind!r}; one of {sorted(DATASETS)}")

    workflows.prepare(_data_config(args, args.kind), rebuild=args.rebuild)


def cmd_report(args):
    from . import workflows

    workflows.report(args.kind, _data_config(args, args.data), args.out, args.split, args.max_scenes,
                     args.radius_graph, args.knn)  # fmt: skip


def cmd_train(args):
    from . import workflows
    from .config import load_config

    flags = {"trainer.devices": args.devices, "trainer.max_epochs": args.epochs, "trainer.max_time": args.max_time}
    overrides = [*args.overrides, *(f"{k}={v}" for k, v in flags.items() if v is not None)]
    if args.force and not args.resume:
        raise ValueError("--force goes with --resume: it resumes a run under changed settings")
    workflows.train_run(load_config(args.config, overrides), args.out, args.resume, args.force)


def cmd_evaluate(args):
    from . import workflows

    workflows.evaluate_checkpoint(args.checkpoint, args.config, args.overrides, args.split, args.out)


def cmd_predict(args):
    from . import workflows

    model, _, config = workflows.model_or_constant_velocity(args.checkpoint, args.config, args.overrides)
    workflows.write_prediction(model, workflows.scene_of(args.scene, config, args.split, args.index), args.out)


def cmd_plot(args):
    from . import workflows

    workflows.plot_checkpoints(args.checkpoint, args.out, args.config, args.overrides, args.split, args.scene,
                               args.index, args.per_regime)  # fmt: skip


def cmd_inspect(args):
    from .checkpoint import inspect_checkpoint

    print(json.dumps(inspect_checkpoint(args.checkpoint), indent=2, default=str))


def cmd_config(args):
    from .config import load_config
    from .config.named import named_configs

    if not args.entries:
        for name, path in named_configs().items():
            print(f"{name:20s} {path.read_text().splitlines()[0].lstrip('# ')}")
        return
    import yaml

    files, overrides = [e for e in args.entries if "=" not in e], [e for e in args.entries if "=" in e]
    print(yaml.safe_dump(load_config(files, overrides), sort_keys=False), end="")


def cmd_demo(args):
    from . import workflows

    workflows.run_demo(args.out, args.minutes, args.train_minutes, args.epochs, args.graph_scenes, args.seed,
                       args.overrides)  # fmt: skip


def _locations(specs: list[str] | None) -> dict | None:
    """``NAME=KEY=VALUE`` and ``NAME=CONFIG`` options (a configuration's name or file; repeated per override or
    configuration) -> name -> entries."""
    if not specs:
        return None
    out: dict = {}
    for spec in specs:
        name, _, entry = spec.partition("=")
        if not name or not entry:
            raise ValueError(f"--location {spec!r}: expected NAME=KEY=VALUE or NAME=CONFIG (a configuration's name "
                             "or file), e.g. i80=data.raw=/data/ngsim/i80 or us101=ngsim")  # fmt: skip
        if "=" not in entry:
            from .config.named import config_file

            config_file(entry)  # a configuration that does not exist is an error here, naming the shipped ones
        out.setdefault(name, []).append(entry)
    return out


def cmd_experiment(args):
    from .experiments import run
    from .experiments.runner import Plan, describe

    plan = Plan(args.config or ["sim"], args.overrides, args.out, _locations(args.location),
                args.models_dir, args.max_minutes, args.max_epochs, args.patience, args.quick, args.noise_unit,
                tuple(args.evaluate_on or ()))  # fmt: skip
    cells = None if args.cells is None else [int(i) for i in args.cells.split(",")]
    if args.plan:
        print("\n".join(describe(args.name, plan, cells)))
        return
    grid = dict(step=args.step, threshold=args.threshold, max_per_regime=args.max_scenes, tolerance=args.tolerance)
    result = run(args.name, plan, cells, **(grid if args.name == "flowadapt" else {}))
    print(Path(args.out, f"{result.get('report', args.name)}.md").read_text())


def _overrides(p, example: str = "protocol=nuscenes graph.varphi=2"):
    p.add_argument("overrides", nargs="*", help=f"key.sub=value pairs overriding the configuration, e.g. {example}")


def _config(p, helptext: str):
    p.add_argument("--config", action="append", default=None, help=helptext)


def _dataset_args(p, positional: str | None = None):
    from .data import DATASETS

    names = ", ".join(f"{name}: {kind.help}" for name, kind in DATASETS.items())
    if positional:
        p.add_argument(positional, nargs="?", default=None, metavar="{" + ",".join(sorted(DATASETS)) + "}",
                       help=f"the dataset (default: the configuration's data.source); {names}")  # fmt: skip
    _config(p, "run configuration(s) (YAML) to start from")
    p.add_argument("--raw", default=None, help="folder of raw files (data.raw)")
    roots = ("--root", "--out") if positional else ("--root",)  # prepare: its output is the dataset folder
    p.add_argument(*roots, default=None, dest="root", help="dataset folder, the processed cache (data.root)")
    p.add_argument("--minutes", type=float, default=None, help="simulated minutes per scenario (sim, sumo)")
    p.add_argument("--seed", type=int, default=None, help="split (and simulation) seed")
    _overrides(p, "protocol=nuscenes data.window.neighbour_range=100 data.options.version=v1.0-mini")


def _simulate(p):
    from .sim.calibration import DRIVER_CALIBRATIONS

    p.add_argument("--demand", type=float, nargs="+", default=[3000.0], help="upstream inflow(s) (veh/h)")
    p.add_argument("--minutes", type=float, default=10.0)
    p.add_argument("--out", required=True, help="output folder")
    p.add_argument("--lanes", type=int, default=3)
    p.add_argument("--length", type=float, default=2000.0, help="road length (m)")
    p.add_argument("--ramp-demand", type=float, default=600.0, help="on-ramp inflow (veh/h); 0: no ramp")
    p.add_argument("--lane-drop", type=float, default=None, help="position of a lane drop (m)")
    p.add_argument("--car-following", choices=("idm", "ovm"), default=None,
                   help="default: idm, or the driver calibration's")  # fmt: skip
    p.add_argument("--drivers", default=None,
                   help=f"a driver calibration: {', '.join(sorted(DRIVER_CALIBRATIONS))} (shipped) or a "
                   "swift-pyg calibrate file")  # fmt: skip
    p.add_argument("--seed", type=int, default=0)


def _calibrate(p):
    p.add_argument("--ngsim", required=True, help="folder of raw NGSIM .txt files")
    p.add_argument("--commonroad", default=None, help="folder of CommonRoad scenario .xml files (complete scenes)")
    p.add_argument("--model", choices=("idm", "ovm"), default="idm")
    p.add_argument("--smooth", type=float, default=1.0, help="seconds over which speeds are averaged")
    p.add_argument("--min-rows", type=int, default=50, help="observations a vehicle needs to be fitted")
    p.add_argument("--minutes", type=float, default=3.0, help="simulated minutes per lane-change threshold tried")
    p.add_argument("--noise", action="store_true", help="drivers take the noise fitted to the residuals")
    p.add_argument("--human", action="store_true",
                   help="human drivers (IDM): reaction times and estimation errors fitted too")  # fmt: skip
    p.add_argument("--regime-lane-changes", action="store_true",
                   help="one MOBIL threshold per regime, matching the real lane-change rate in each")  # fmt: skip
    p.add_argument("--out", required=True, help="the driver calibration file to write (JSON)")


def _prepare(p):
    _dataset_args(p, "kind")
    p.add_argument("--rebuild", action="store_true", help="build the cache again, even where one is at hand")


def _train(p):
    _config(p, "a shipped configuration's name (swift-pyg config lists them) or a YAML file; repeated: merged in order")
    p.add_argument("--out", required=True, help="run folder: checkpoints, CSV logs, config.yaml, test.json")
    p.add_argument(
        "--resume",
        action="store_true",
        help="continue the run in --out from its last checkpoint, under the settings it was trained with",
    )
    p.add_argument("--force", action="store_true", help="with --resume: resume under changed settings anyway")
    p.add_argument("--devices", type=int, default=None, help="processes (DDP) or GPUs; trainer.devices")
    p.add_argument("--epochs", type=int, default=None, help="trainer.max_epochs")
    p.add_argument("--max-time", default=None, help="trainer.max_time, DD:HH:MM:SS")
    _overrides(p)


def _evaluate(p):
    from .data.splits import READ_SPLITS

    p.add_argument("--checkpoint", required=True)
    _config(p, "default: the configuration saved in the checkpoint")
    p.add_argument("--split", choices=READ_SPLITS, default="test")
    p.add_argument("--out", default=None, help="folder for metrics.json / metrics.md")
    _overrides(p, "data.root=DIR")


def _scene_args(p, out: str | None):
    from .data.splits import READ_SPLITS

    _config(p, "without --checkpoint: the dataset's configuration(s)")
    p.add_argument("--scene", default=None, help="scene file (.json of Scene fields, or a saved Data .pt)")
    p.add_argument("--split", choices=READ_SPLITS, default="test",
                   help="without --scene: a scene of the checkpoint's (or --config's) dataset")  # fmt: skip
    p.add_argument("--index", type=int, default=0)
    p.add_argument("--out", default=out)
    _overrides(p, "data.source=commonroad data.raw=DIR")


def _predict(p):
    p.add_argument("--checkpoint", default=None, help="a training checkpoint (default: constant velocity)")
    _scene_args(p, None)


def _plot(p):
    p.add_argument("--checkpoint", action="append", default=None,
                   help="a training checkpoint (default: constant velocity); several side by side with --per-regime "
                   "(SWIFT against SWIFT*), each labelled as LABEL=PATH or by its run folder")  # fmt: skip
    p.add_argument("--per-regime", action="store_true",
                   help="a scene of each flow regime (the busiest) per row, models side by side")  # fmt: skip
    _scene_args(p, "prediction.png")


def _inspect(p):
    p.add_argument("checkpoint", help="a training checkpoint")


def _report(p):
    from .data import DATASETS
    from .data.splits import READ_SPLITS
    from .edges import RADIUS_M
    from .workflows.reports import REPORTS

    p.add_argument("kind", choices=REPORTS)
    p.add_argument("--data", choices=sorted(DATASETS), default=None, help="the dataset (data.source)")
    p.add_argument("--split", choices=READ_SPLITS, default="test")
    p.add_argument("--out", required=True)
    p.add_argument("--max-scenes", type=int, default=None)
    p.add_argument("--radius-graph", type=float, default=RADIUS_M, help="radius of the baseline radius graph (m)")
    p.add_argument("--knn", type=int, default=3, help="k of the baseline k-NN graph")
    _dataset_args(p)


def _experiment(p):
    from .data.transforms import NOISE_UNIT_M
    from .experiments import EXPERIMENTS
    from .runs import add_cap_arguments

    p.add_argument("name", choices=sorted(EXPERIMENTS))
    _config(p, "the dataset's configuration(s), names or files (default: sim)")
    p.add_argument("--out", default="runs/experiments", help="runs, datasets and tables (shared by experiments)")
    p.add_argument(
        "--models-dir", default=None, help="the folder of the model files cells name (default: the shipped ones)"
    )
    p.add_argument("--location", action="append", default=None, metavar="NAME=KEY=VALUE|NAME=CONFIG",
                   help="a configuration (name or file) or override of a location (other data a table trains or "
                   "evaluates "
                   "on), repeated per entry (default: the simulator's on_ramp and lane_drop layouts)")  # fmt: skip
    p.add_argument("--evaluate-on", action="append", default=None, metavar="NAME",
                   help="accuracy: a location every run is also evaluated on (all its windows)")  # fmt: skip
    p.add_argument("--cells", default=None, help="comma-separated indices of the cells to run (see --plan)")
    p.add_argument("--plan", action="store_true", help="list the cells and their run folders; train nothing")
    p.add_argument("--quick", action="store_true", help="a small SWIFT, two one-minute epochs, little simulated data")
    add_cap_arguments(p)
    p.add_argument("--noise-unit", type=float, default=NOISE_UNIT_M,
                   help="metres of noise (std) per unit of rho (robustness, structural_priors)")  # fmt: skip
    grid = p.add_argument_group("the flowadapt experiment's alpha / beta / gamma grid")
    grid.add_argument("--step", type=float, default=0.2, help="grid step over [0.1, 0.9] (the paper: 0.1)")
    grid.add_argument("--threshold", type=float, default=0.6, help="regime confidence of the scenes")
    grid.add_argument("--max-scenes", type=int, default=300, help="confident scenes per regime at most")
    grid.add_argument("--tolerance", type=float, default=0.01, help="relative error of the optimal ranges")
    _overrides(p, "data.options.minutes=8")


def _config_command(p):
    p.add_argument("entries", nargs="*", metavar="CONFIG | KEY=VALUE",
                   help="shipped configurations' names or YAML files, merged in order, then key.sub=value overrides "
                   "(none: list the shipped configurations)")  # fmt: skip


def _demo(p):
    import inspect

    from .workflows.demo import run_demo

    default = {name: parameter.default for name, parameter in inspect.signature(run_demo).parameters.items()}
    p.add_argument("--out", default="demo_output")
    p.add_argument("--minutes", type=float, default=default["minutes"], help="simulated minutes per regime")
    p.add_argument("--train-minutes", type=float, default=default["train_minutes"],
                   help="training budget of each model, SWIFT and the LSTM alike (min)")  # fmt: skip
    p.add_argument("--epochs", type=int, default=default["epochs"],
                   help="most epochs of each model, the span of the learning-rate schedule")  # fmt: skip
    p.add_argument("--graph-scenes", type=int, default=default["graph_scenes"], help="scenes in the graph report")
    p.add_argument("--seed", type=int, default=default["seed"])
    _overrides(p, "data.window.stride_sec=2")


#: The optional dependencies a command may need, and the extra that installs each.
EXTRAS = {
    "lightning": "train",
    "torchmetrics": "train",
    "nuscenes": "nuscenes",
    "sumolib": "sumo",
    "traci": "sumo",
    "tensorboard": "tensorboard",
}

#: name -> (help, the function adding its arguments, the function running it).
COMMANDS = {
    "simulate": ("run the built-in traffic simulator and write NGSIM raw files", _simulate, cmd_simulate),
    "calibrate": ("fit the simulator's drivers (car-following, lane changes) to real trajectories", _calibrate,
                  cmd_calibrate),
    "prepare": ("build (and cache) a dataset with regime labels and E_op, the cache that train / evaluate / report "
                "read, with a report of what was kept", _prepare, cmd_prepare),
    "train": ("train a model from a YAML configuration (Lightning; CPU or CUDA, DDP)", _train, cmd_train),
    "evaluate": ("metrics of a checkpoint (and constant velocity), overall and per regime", _evaluate, cmd_evaluate),
    "predict": ("K trajectories with probabilities of every agent of a scene, as JSON", _predict, cmd_predict),
    "plot": ("PNG of a scene: history, ground truth, the K modes, the interaction graph", _plot, cmd_plot),
    "config": ("list the shipped configurations, or print the whole configuration that names and overrides give",
               _config_command, cmd_config),
    "inspect": ("what a checkpoint holds: format, model, protocol, epoch, weights, data", _inspect, cmd_inspect),
    "report": ("reports over a dataset: 'graphs' (small-world metrics of E_op vs baselines), 'regimes' (shares of "
               "the flow regimes)", _report, cmd_report),
    "experiment": ("a table of the paper's experiments: train its cells (resumable, each under the same caps), "
                   "evaluate them, write the table beside the published one", _experiment, cmd_experiment),
    "demo": ("the main job on the built-in simulator's traffic: train, evaluate, report", _demo, cmd_demo),
}  # fmt: skip


def build_parser(commands=None) -> argparse.ArgumentParser:
    """The parser of every command (``commands=None``) or with the options of ``commands`` only: the others are
    listed by name and help, their options (and what those import) left out."""
    parser = argparse.ArgumentParser(
        prog="swift-pyg",
        description="SWIFT trajectory prediction: data, training, "
        "evaluation, reports and the paper's experiments (swift_pyg " + __version__ + ")",
    )
    parser.add_argument("--version", action="version", version=f"swift-pyg {__version__}")
    sub = parser.add_subparsers(dest="command", required=True)
    for name, (helptext, arguments, command) in COMMANDS.items():
        p = sub.add_parser(name, help=helptext)
        if commands is None or name in commands:
            arguments(p)
        p.set_defaults(func=command)
    return parser


def main(argv=None):
    argv = sys.argv[1:] if argv is None else list(argv)
    parser = build_parser([next((token for token in argv if token in COMMANDS), None)])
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
    except (ValueError, FileNotFoundError, FileExistsError) as error:  # ConfigError and SceneError are ValueErrors
        sys.exit(f"swift-pyg: error: {error}")
    except ModuleNotFoundError as error:
        if error.name not in EXTRAS:
            raise
        sys.exit(f"swift-pyg: error: {args.command} needs {error.name}: pip install 'swift_pyg[{EXTRAS[error.name]}]'")


if __name__ == "__main__":
    main()
