"""Realism report: the simulator's traffic, uncalibrated and calibrated, against real US-101 trajectories.

    python benchmarks/realism.py [--quick] [--raw DIR] [--drivers us101|FILE] [--minutes M] [--out DIR]

The real side is the raw NGSIM files of ``--raw`` (../shared/data/ngsim/us101 by default); each simulated side
is the default traffic (:func:`swift_pyg.data.regime_scenarios`, three regimes, ``--minutes`` each, seed 0),
once with the uncalibrated drivers and once with the driver calibration ``--drivers``. Every quantity of
:func:`swift_pyg.sim.realism.trajectory_quantities` is taken the same way on all sides (positions smoothed
over 1 s before each difference). Prints, per regime (of each row's spacing) and overall, the
Kolmogorov-Smirnov distance of each distribution to the real one for both simulators, the RMS difference of
the speed-density diagrams and the relative difference of the lane-change rates, with the issue's goal
(calibrated at most half the uncalibrated distance); writes realism.json and realism.png.
"""

from __future__ import annotations

import time
from pathlib import Path

from swift_pyg.data import regime_scenarios
from swift_pyg.data.ngsim_io import read_ngsim_columns
from swift_pyg.sim import simulate
from swift_pyg.sim.realism import QUANTITIES, concat_quantities, realism, trajectory_quantities
from swift_pyg.viz import plot_realism

from _common import ngsim_parser, table, write


def simulated_quantities(minutes: float, drivers: str | None, smooth: float) -> dict:
    scenarios = regime_scenarios(minutes, drivers=drivers).values()
    return concat_quantities([trajectory_quantities(simulate(c).columns, smooth_s=smooth) for c in scenarios])


def main():
    p = ngsim_parser(__doc__, root=None)
    p.add_argument("--drivers", default="us101", help="a driver calibration: a shipped one's name or a file")
    p.add_argument("--minutes", type=float, default=8.0, help="simulated minutes per regime")
    p.add_argument("--smooth", type=float, default=1.0, help="seconds of the moving average before each difference")
    args = p.parse_args()
    minutes = 1.0 if args.quick else args.minutes
    start = time.perf_counter()
    files = sorted(Path(args.raw).glob("*.txt"))
    real = [trajectory_quantities(read_ngsim_columns(f), smooth_s=args.smooth) for f in files]
    sets = {"real (US-101)": concat_quantities(real)}
    sets["simulator"] = simulated_quantities(minutes, None, args.smooth)
    sets["calibrated"] = simulated_quantities(minutes, args.drivers, args.smooth)
    real = sets["real (US-101)"]
    before, after = realism(real, sets["simulator"]), realism(real, sets["calibrated"])
    rows = []
    for group in before["ks"]:
        for name in QUANTITIES:
            b, a = before["ks"][group][name], after["ks"][group][name]
            rows.append({"group": group, "distance": f"KS {name}", "simulator": f"{b:.3f}", "calibrated": f"{a:.3f}",
                         "ratio": f"{a / b:.2f}" if b else "", "goal <= 0.5": "yes" if a <= 0.5 * b else "no",
                         "rows real/sim/cal": f"{before['rows'][group]['real']}/{before['rows'][group]['simulated']}/"
                                              f"{after['rows'][group]['simulated']}"})  # fmt: skip
        b, a = before["lane_changes"][group]["relative_difference"], after["lane_changes"][group]["relative_difference"]
        rows.append({"group": group, "distance": "lane changes /veh-km (rel.)", "simulator": f"{b:.3f}",
                     "calibrated": f"{a:.3f}", "ratio": f"{a / b:.2f}" if b else "",
                     "goal <= 0.5": "yes" if a <= 0.5 * b else "no",
                     "rows real/sim/cal": f"{before['lane_changes'][group]['real']:.2f}/"
                                          f"{before['lane_changes'][group]['simulated']:.2f}/"
                                          f"{after['lane_changes'][group]['simulated']:.2f}"})  # fmt: skip
    b, a = before["fundamental_diagram"]["rms_speed_difference"], after["fundamental_diagram"]["rms_speed_difference"]
    rows.append({"group": "overall", "distance": "speed-density RMS (m/s)", "simulator": f"{b:.2f}",
                 "calibrated": f"{a:.2f}", "ratio": f"{a / b:.2f}", "goal <= 0.5": "yes" if a <= 0.5 * b else "no",
                 "rows real/sim/cal": f"bins {before['fundamental_diagram']['bins_compared']}/"
                                      f"{after['fundamental_diagram']['bins_compared']}"})  # fmt: skip
    text = table(rows, list(rows[0]))
    print(text)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    title = f"US-101 against the simulator ({minutes:g} min per regime, {args.smooth:g} s smoothing)"
    plot_realism(sets, out / "realism.png", title=title)
    result = {"real_files": [f.name for f in files], "drivers": args.drivers, "simulated_minutes": minutes,
              "smooth_s": args.smooth,
              "simulator": before, "calibrated": after, "quick": args.quick,
              "minutes": (time.perf_counter() - start) / 60}  # fmt: skip
    write(__file__, args.out, result, "```\n" + text + "\n```")


if __name__ == "__main__":
    main()
