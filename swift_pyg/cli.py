"""The ``swift-pyg`` command line: ``simulate``, ``prepare``, ``demo``."""
from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

from .data import NGSIM, SimulatedTraffic, WindowConfig, regime_scenarios, write_ngsim_raw
from .models import ConstantVelocity
from .sim import LaneDrop, OnRamp, Road, SimConfig, simulate
from .train import evaluate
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


def _rmse_table(rows: dict[str, dict]) -> str:
    """Markdown table of RMSE per horizon, one row per model."""
    first = next(iter(rows.values()))
    head = "| model | windows | " + " | ".join(f"RMSE {h} s" for h in first["horizons_s"]) + " |"
    lines = [head, "|" + "---|" * (len(first["horizons_s"]) + 2)]
    for name, r in rows.items():
        lines.append(f"| {name} | {r['n_windows']} | " + " | ".join(f"{v:.2f}" for v in r["rmse"]) + " |")
    return "\n".join(lines)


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
    for split in ("train", "val", "test"):
        ds = NGSIM(args.root, split, raw_dir=args.raw, config=config, seed=args.seed)
        print(f"{split}: {len(ds)} windows")
    print(json.dumps(ds.report, indent=2))


def cmd_demo(args):
    """Simulate the default traffic, build the dataset, evaluate the constant-velocity baseline."""
    start = time.perf_counter()
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    config = _window_config(args)
    scenarios = regime_scenarios(minutes=args.minutes, seed=args.seed)
    sets = {split: SimulatedTraffic(str(out / "data"), split, scenarios=scenarios, config=config)
            for split in ("train", "val", "test")}
    print("dataset: " + ", ".join(f"{split} {len(ds)} windows" for split, ds in sets.items()))
    model = ConstantVelocity(horizon=config.fut_steps, dt=1.0 / config.hz)
    rows = {"constant velocity": evaluate(model, sets["test"])}
    table = _rmse_table(rows)
    print(table)
    (out / "metrics.json").write_text(json.dumps({"dataset": "sim", "split": "test", "models": rows,
                                                  "report": sets["test"].report}, indent=2))
    (out / "metrics.md").write_text(table + "\n")
    print(f"wrote {out / 'metrics.json'} and {out / 'metrics.md'} in {time.perf_counter() - start:.1f} s")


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

    p = sub.add_parser("prepare", help="build (and cache) the NGSIM dataset from raw trajectory files")
    p.add_argument("--raw", required=True, help="folder with NGSIM .txt / .csv files")
    p.add_argument("--root", required=True, help="dataset folder (processed files go here)")
    p.add_argument("--seed", type=int, default=0, help="split seed")
    _window_args(p)
    p.set_defaults(func=cmd_prepare)

    p = sub.add_parser("demo", help="the main job on the built-in simulator's traffic")
    p.add_argument("--out", default="demo_output")
    p.add_argument("--minutes", type=float, default=3.0, help="simulated minutes per regime")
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
