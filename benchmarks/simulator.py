"""Simulator throughput: vehicle-steps per second on a 3-lane, 2 km road over 10 simulated minutes.

    python benchmarks/simulator.py [--quick] [--out DIR]

Goal (issue 2): a 10-minute simulation of ~300 vehicles in under 10 s on this 2-core machine.
Writes simulator.json and simulator.png (space-time diagram of the high-demand IDM run).
"""

from __future__ import annotations

import time

import numpy as np

from swift_pyg.data import regime_scenarios
from swift_pyg.sim import Simulator
from swift_pyg.viz import plot_space_time

from _common import parser, table, write


def main():
    args = parser(__doc__).parse_args()
    minutes = 2.0 if args.quick else 10.0
    rows, high = [], None
    for regime, base in regime_scenarios(minutes=minutes).items():
        for model in ("idm", "ovm"):
            config = type(base)(**{**{f: getattr(base, f) for f in base.__dataclass_fields__}, "car_following": model})
            sim = Simulator(config)
            start = time.perf_counter()
            result = sim.run()
            wall = time.perf_counter() - start
            s = result.summary
            frames = result.columns["Frame_ID"]
            on_road = np.bincount(frames.astype(np.int64)) if len(frames) else np.zeros(1)
            all_steps = s["vehicle_steps"]  # recorded (after warm-up) vehicle-steps at 10 Hz = simulation steps
            rows.append(
                {
                    "regime": regime,
                    "model": model,
                    "demand veh/h": f"{config.demand:g}",
                    "mean on road": f"{on_road.mean():.0f}",
                    "max on road": int(on_road.max()),
                    "vehicles": s["vehicles_recorded"],
                    "mean speed m/s": f"{s['mean_speed']:.1f}",
                    "wall s": f"{wall:.2f}",
                    "vehicle-steps/s": f"{all_steps / wall:,.0f}",
                    "_wall": wall,
                    "_steps_per_s": all_steps / wall,
                    "_summary": {k: v for k, v in s.items() if k != "config"},
                }
            )
            if regime == "congested" and model == "idm":
                high = result
    shown = [k for k in rows[0] if not k.startswith("_")]
    print(f"3-lane, 2 km road with an on-ramp; {minutes:g} simulated minutes after 1 minute of warm-up, dt = 0.1 s")
    print(table(rows, shown))
    congested = [r for r in rows if r["regime"] == "congested"]
    print(
        "goal: ~300 vehicles for 10 minutes in under 10 s -> "
        + ", ".join(f"{r['model']}: {r['mean on road']} on the road on average, {r['wall s']} s" for r in congested)
    )
    path = write(
        __file__,
        args.out,
        {
            "minutes": minutes,
            "runs": [
                {
                    **{k: r[k] for k in shown},
                    "wall_s": r["_wall"],
                    "vehicle_steps_per_s": r["_steps_per_s"],
                    "summary": r["_summary"],
                }
                for r in rows
            ],
        },
    )
    plot_space_time(high.columns, path.with_suffix(".png"), title="congested regime, IDM")


if __name__ == "__main__":
    main()
