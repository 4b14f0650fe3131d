"""The ``swift-pyg`` command line: ``simulate``, ``prepare``, ``train``, ``evaluate``, ``predict``, ``plot``,
``report``, ``demo``."""
from __future__ import annotations

import argparse
import json
import sys
import time
from dataclasses import asdict
from pathlib import Path

from .data import (FILE_DATASETS, NuScenes, SimulatedTraffic, WindowConfig, regime_scenarios, sumo_regime_scenarios,
                   write_ngsim_raw)
from .flow import FlowRegimeLabel
from .flow.report import regime_report
from .sim import LaneDrop, OnRamp, Road, SimConfig, simulate
from .smallworld import AnnealSchedule
from .smallworld.report import graph_report
from .train.commands import add_parsers as add_train_parsers
from .viz import plot_space_time


def _window_args(parser):
    g = parser.add_argument_group("scenes")
    g.add_argument("--hz", type=float, default=5.0, help="scene sampling rate (Hz)")
    g.add_argument("--hist", type=float, default=3.0, help="history (s)")
    g.add_argument("--fut", type=float, default=5.0, help="prediction horizon (s)")
    g.add_argument("--min-future", type=float, default=None, help="shortest future kept (s), default --fut")
    g.add_argument("--stride", type=float, default=1.0, help="spacing of t0 (s)")
    g.add_argument("--range", type=float, default=90 * 0.3048, dest="neighbour_range",
                   help="neighbourhood half-length along the road (m), default 90 ft")


def _window_config(args) -> WindowConfig:
    return WindowConfig(hz=args.hz, hist_sec=args.hist, fut_sec=args.fut, min_future_sec=args.min_future,
                        stride_sec=args.stride, neighbour_range=args.neighbour_range)


def cmd_simulate(args):
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    road = Road(length=args.length, lanes=args.lanes,
                on_ramp=None if args.ramp_demand <= 0 else OnRamp(demand=args.ramp_demand),
                lane_drop=None if args.lane_drop is None else LaneDrop(args.lane_drop))
    for demand in args.demand:
        config = SimConfig(road=road, demand=demand, minutes=args.minutes, car_following=args.car_following,
                           seed=args.seed)
        start = time.perf_counter()
        result = simulate(config, progress=True)
        name = out / f"sim-demand{demand:g}-seed{args.seed}"
        write_ngsim_raw(name.with_suffix(".txt"), result.columns)
        name.with_suffix(".json").write_text(json.dumps(result.summary, indent=2))
        plot_space_time(result.columns, name.with_suffix(".png"), title=f"{demand:g} veh/h, {args.car_following}")
        s = result.summary
        print(f"{name.with_suffix('.txt')}: {s['vehicles_recorded']} vehicles, {s['vehicle_steps']} vehicle-steps, "
              f"mean speed {s['mean_speed']:.1f} m/s, {s['still_queued']} still queued at the entrance "
              f"({time.perf_counter() - start:.1f} s)")




def cmd_prepare(args):
    config = _window_config(args)
    if args.kind != "sumo" and args.raw is None:
        sys.exit(f"swift-pyg: error: prepare {args.kind} needs --raw DIR")
    for split in ("train", "val", "test"):
        if args.kind == "sumo":  # SUMO runs the default regime scenarios
            ds = SimulatedTraffic(args.root, split, scenarios=sumo_regime_scenarios(args.minutes, args.seed),
                                  config=config, seed=args.seed)
        elif args.kind == "nuscenes":  # the prediction challenge's 2 Hz, 2 s + 6 s windows and splits
            ds = NuScenes(args.root, split, raw_dir=args.raw, version=args.version)
        else:
            ds = FILE_DATASETS[args.kind](args.root, split, raw_dir=args.raw, config=config, seed=args.seed)
        print(f"{split}: {len(ds)} windows")
    print(json.dumps(ds.report, indent=2))


def cmd_demo(args):
    """The main job: simulate the default traffic, train SWIFT and the LSTM baseline for a few minutes,
    evaluate both against constant velocity (overall and per regime), and write the metrics table, the
    graph report and a prediction plot into ``--out``."""
    from .train.commands import evaluation_table, plot_scene
    from .train.config import load_config, max_time, validate
    from .train.data import make_dataset
    from .train.fit import best_checkpoint, load_model, train
    from .train.models import build_model

    start = time.perf_counter()
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    common = [f"data.root={out / 'data'}", f"data.minutes={args.minutes}", f"seed={args.seed}"]
    window = _window_config(args)
    runs = {}
    for name, minutes, epochs in (("swift", args.swift_minutes, args.epochs), ("lstm", args.lstm_minutes, args.epochs)):
        config = load_config(None, [*common, f"trainer.max_epochs={epochs}", f"trainer.max_time={max_time(minutes)}"])
        config["data"]["window"] = asdict(window)
        if name == "lstm":
            config["model"] = {"name": "lstm", "config": {}}
        config = validate(config)
        run = out / "runs" / name
        if (run / "checkpoints" / "last.ckpt").exists():
            print(f"{name}: reusing the run in {run}")
        else:
            print(f"training {name} for at most {minutes:g} min")
            train(config, run)
        runs[name] = load_model(best_checkpoint(run))[0]
    test = make_dataset(config["data"], "test", config["seed"], log=False)
    runs["constant_velocity"] = build_model("constant_velocity", {}, window.fut_steps, 1.0 / window.hz)
    evaluation_table(runs, test, out, title=f"simulated traffic, test split ({len(test)} windows)")
    graph_report(test, out / "graphs", title="simulated traffic, test", max_scenes=args.graph_scenes,
                 seed=args.seed, progress=False)
    busiest = max(range(min(len(test), 500)), key=lambda i: int(test[i].num_nodes))
    plot_scene(runs["swift"], test[busiest], out / "prediction.png", title=f"SWIFT, test scene {busiest}")
    print(f"wrote {out / 'metrics.md'}, {out / 'graphs'}, {out / 'prediction.png'} "
          f"in {time.perf_counter() - start:.0f} s")


def _dataset(args, split: str):
    """The dataset a report reads: raw files (``--raw``) or the simulator's default traffic."""
    config = _window_config(args)
    if args.data in FILE_DATASETS:
        if args.raw is None:
            sys.exit(f"swift-pyg: error: --data {args.data} needs --raw DIR (the raw files)")
        return FILE_DATASETS[args.data](args.root, split, raw_dir=args.raw, config=config)
    return SimulatedTraffic(args.root, split, scenarios=regime_scenarios(minutes=args.minutes), config=config)


def cmd_report(args):
    dataset = _dataset(args, args.split)
    if args.kind == "regimes":
        regime_report(dataset, args.out, title=f"{args.data} {args.split}")
        print(f"wrote {Path(args.out) / 'regime_report.json'}, .md and .png")
        return
    schedule = AnnealSchedule(t0=args.t0, eta=args.eta, iterations=args.iterations)
    dataset.transform = FlowRegimeLabel()  # the report also groups scenes by flow regime
    graph_report(dataset, args.out, title=f"{args.data} {args.split}", max_scenes=args.max_scenes,
                 radius=args.radius_graph, k=args.knn, schedule=schedule, alpha=args.alpha, beta=args.beta,
                 varphi=args.varphi, distance=args.distance, seed=args.seed)
    print(f"wrote {Path(args.out) / 'graph_report.json'}, .md and .png")


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="swift-pyg", description=__doc__)
    sub = parser.add_subparsers(dest="command", required=True)

    p = sub.add_parser("simulate", help="run the built-in traffic simulator and write NGSIM raw files")
    p.add_argument("--demand", type=float, nargs="+", default=[3000.0], help="upstream inflow(s) (veh/h)")
    p.add_argument("--minutes", type=float, default=10.0)
    p.add_argument("--out", required=True, help="output folder")
    p.add_argument("--lanes", type=int, default=3)
    p.add_argument("--length", type=float, default=2000.0, help="road length (m)")
    p.add_argument("--ramp-demand", type=float, default=600.0, help="on-ramp inflow (veh/h); 0: no ramp")
    p.add_argument("--lane-drop", type=float, default=None, help="position of a lane drop (m)")
    p.add_argument("--car-following", choices=("idm", "ovm"), default="idm")
    p.add_argument("--seed", type=int, default=0)
    p.set_defaults(func=cmd_simulate)

    p = sub.add_parser("prepare", help="build (and cache) a dataset from raw files, with a report of what was kept")
    p.add_argument("kind", nargs="?", choices=sorted([*FILE_DATASETS, "nuscenes", "sumo"]), default="ngsim",
                   help="ngsim: trajectory .txt / portal .csv; commonroad: scenario .xml; highd: XX_tracks.csv "
                        "with its tracksMeta / recordingMeta; mat: CS-LSTM TrainSet/ValSet/TestSet.mat (feet); nuscenes: the dataroot "
                        "(extra nuscenes; its own 2 Hz windows); sumo: run "
                        "SUMO's default regime scenarios (no --raw)")
    p.add_argument("--raw", default=None, help="folder of raw files")
    p.add_argument("--minutes", type=float, default=5.0, help="simulated minutes per scenario (sumo)")
    p.add_argument("--version", default="v1.0-trainval", help="nuScenes version (nuscenes), e.g. v1.0-mini")
    p.add_argument("--root", "--out", required=True, dest="root", help="dataset folder (processed files go here)")
    p.add_argument("--seed", type=int, default=0, help="split seed")
    _window_args(p)
    p.set_defaults(func=cmd_prepare)

    add_train_parsers(sub)

    p = sub.add_parser("report", help="reports over a dataset: 'graphs' (small-world metrics of E_op vs "
                                      "baselines), 'regimes' (shares of the flow regimes)")
    p.add_argument("kind", choices=("graphs", "regimes"))
    p.add_argument("--data", choices=("sim", *sorted(FILE_DATASETS)), default="sim")
    p.add_argument("--raw", default=None, help="NGSIM folder (with --data ngsim)")
    p.add_argument("--root", required=True, help="dataset folder (cache)")
    p.add_argument("--split", choices=("train", "val", "test"), default="test")
    p.add_argument("--out", required=True)
    p.add_argument("--max-scenes", type=int, default=None)
    p.add_argument("--minutes", type=float, default=3.0, help="simulated minutes per regime (with --data sim)")
    p.add_argument("--alpha", type=float, default=0.45)
    p.add_argument("--beta", type=float, default=0.55)
    p.add_argument("--varphi", type=float, default=3.0)
    p.add_argument("--distance", choices=("t0", "history"), default="t0")
    p.add_argument("--t0", type=float, default=1.0, help="annealing start temperature")
    p.add_argument("--eta", type=float, default=0.98, help="cooling rate")
    p.add_argument("--iterations", type=int, default=300, help="annealing iterations H")
    p.add_argument("--radius-graph", type=float, default=15.0, help="radius of the baseline radius graph (m)")
    p.add_argument("--knn", type=int, default=3, help="k of the baseline k-NN graph")
    p.add_argument("--seed", type=int, default=0)
    _window_args(p)
    p.set_defaults(func=cmd_report)

    p = sub.add_parser("demo", help="the main job on the built-in simulator's traffic: train, evaluate, report")
    p.add_argument("--out", default="demo_output")
    p.add_argument("--minutes", type=float, default=3.0, help="simulated minutes per regime")
    p.add_argument("--swift-minutes", type=float, default=3.0, help="training time of SWIFT (min)")
    p.add_argument("--lstm-minutes", type=float, default=1.0, help="training time of the LSTM baseline (min)")
    p.add_argument("--epochs", type=int, default=8, help="epochs the learning-rate schedule spans")
    p.add_argument("--graph-scenes", type=int, default=300, help="scenes in the graph report")
    p.add_argument("--seed", type=int, default=0)
    _window_args(p)
    p.set_defaults(func=cmd_demo)
    return parser


def main(argv=None):
    args = build_parser().parse_args(argv)
    if getattr(args, "raw", None) is not None and not Path(args.raw).is_dir():
        sys.exit(f"swift-pyg: error: --raw {args.raw}: no such folder")
    args.func(args)


if __name__ == "__main__":
    main()
