"""Sim-to-real: models trained on the calibrated simulator, on the US-101 data, and pretrained on the first then
fine-tuned on the second, all evaluated on real windows.

    python benchmarks/sim_to_real.py [--quick] [--rows ROW,...] [--calibration us101|none|FILE] [--out DIR]

Rows (``--rows``): ``constant_velocity``, and for the LSTM and SWIFT each ``<model>_sim`` (trained on the
simulator's dense traffic: configs/sim.yaml, 8 simulated minutes per regime, t0 every 2 s, drivers of
``--calibration``), ``<model>_real`` (trained on the US-101 training split: configs/ngsim.yaml) and
``<model>_finetuned`` (``<model>_sim``'s best checkpoint as ``model.init_from``, then trained on the US-101
training split with ``--finetune-lr``). Every run trains under the accuracy benchmark's caps (early stopping on
the validation loss, ``--max-epochs``, ``--max-minutes``, plateau schedule), one seed, kept in
``<out>/sim_to_real/<row>/`` (finished runs skipped, interrupted ones resumed). Every row is evaluated on the
same windows, cut as the US-101 data is: the US-101 test split, and every window of the CommonRoad US-101
scenes. Each row's ``departure`` says where its error comes from: how far its prediction departs from constant
velocity along the heading at 5 s, against how far the real future does, and how the two correlate
(:func:`swift_pyg.metrics.departure_result`); a finished row evaluated before it was measured gets it when its
checkpoints are at hand. Writes ``sim_to_real.json`` / ``.md`` with the issue's goals (sim-trained SWIFT at or
below constant velocity on both sets; fine-tuned SWIFT below SWIFT trained on US-101 alone at 3, 4 and 5 s).
"""

from __future__ import annotations

import json
import time
from pathlib import Path

from swift_pyg.checkpoint import best_checkpoint
from swift_pyg.config import dataset_from_config, load_config, protocol, transfer_dataset
from swift_pyg.protocol import HIGHWAY
from swift_pyg.report_io import markdown_table
from swift_pyg.runs import QUICK_SIM, QUICK_SWIFT
from swift_pyg.runs.caps import add_cap_arguments, caps_of
from swift_pyg.runs.ledger import fit_run, has_weights, is_finished, run_model, stopped_by
from swift_pyg.sim.calibration import load_driver_calibration
from swift_pyg.train import evaluate

from _common import REPO, parser, selected, write

SHARED = REPO.parent / "shared" / "data"
MODEL_FILES = {"constant_velocity": "configs/models/constant_velocity.yaml", "lstm": "configs/models/lstm.yaml",
               "swift": None}  # fmt: skip
#: row -> (model, training): "sim", "real" or "finetuned" (sim, then real)
ROWS = {"constant_velocity": ("constant_velocity", "real")}
ROWS.update({f"{m}_{t}": (m, t) for m in ("lstm", "swift") for t in ("sim", "real", "finetuned")})
SETS = ("us101_test", "commonroad")


def drivers(calibration: str) -> dict | None:
    """What the ``_sim`` rows' drivers were: the calibration's model, fitted vehicles, threshold and noise."""
    if calibration == "none":
        return None
    c = load_driver_calibration(calibration)
    return {"model": c.model, "vehicles": len(c.fits[c.model]["samples"]), "threshold": c.lane_change_threshold,
            "acceleration_noise": c.acceleration_noise, "command": c.source.get("command")}  # fmt: skip


def row_config(row: str, args) -> dict:
    model, training = ROWS[row]
    root = Path(args.out) / "sim_to_real"
    quick = list(QUICK_SWIFT) if args.quick and model == "swift" else []
    limits = caps_of(args)
    extra = [REPO / MODEL_FILES[model]] if MODEL_FILES[model] else []
    if training == "sim":
        calibration = "null" if args.drivers == "none" else args.drivers
        data = ["data.options.minutes=8", "data.window.stride_sec=2.0", f"data.options.drivers={calibration}"]
        data += list(QUICK_SIM) if args.quick else []
        files, data = [REPO / "configs/sim.yaml", *extra], data + [f"data.root={root / 'sim_dataset'}"]
    else:
        files = [REPO / "configs/ngsim.yaml", *extra]
        data = [f"data.raw={args.raw}", f"data.root={root / 'us101_dataset'}"]
        data += ["data.window.stride_sec=4.0"] if args.quick else []
    if training == "finetuned":
        # the pretrained run's best checkpoint by name, which its training always writes (early stopping watches
        # val_loss): a finished row whose checkpoints were not kept (a clone) stays the same run
        start = root / f"{model}_sim" / "checkpoints" / "best.ckpt"
        data += [f"model.init_from={start}", f"optim.lr={args.finetune_lr}"]
    return load_config(files, [*data, *quick, *limits, "data.seed=0", "seed=0"])


def evaluation_sets(config: dict, args) -> dict:
    """The real windows every row is scored on, cut as ``config`` (the US-101 data's) cuts them."""
    root = Path(args.out) / "sim_to_real" / "commonroad_dataset"
    other = load_config(None, ["data.source=commonroad", f"data.raw={args.commonroad}", f"data.root={root}"])
    return {"us101_test": dataset_from_config(config, "test", log=False), "commonroad": transfer_dataset(config, other)}


def run_row(row: str, sets: dict, reference, args) -> dict:
    """Train ``row`` unless finished, and score it on ``sets`` with its departures from ``reference``."""
    folder = Path(args.out) / "sim_to_real" / row
    done = folder / "result.json"
    config = row_config(row, args)
    if done.is_file() and is_finished(config, folder):
        kept = json.loads(done.read_text())
        if "departure" in kept[SETS[0]] or (has_weights(config) and not best_checkpoint(folder).is_file()):
            print(f"{row}: finished, skipped ({done})")
            return kept
        print(f"{row}: finished, evaluated again for its departures ({done})")
        summary = kept
    else:
        summary, _ = fit_run(config, folder, row)
    net = run_model(config, folder)
    start = time.perf_counter()
    result = {"row": row, "epochs": summary["epochs"], "minutes": summary["minutes"],
              **{name: evaluate(net, data, protocol(config), reference=reference) for name, data in sets.items()},
              "evaluation_seconds": time.perf_counter() - start}  # fmt: skip
    done.parent.mkdir(parents=True, exist_ok=True)  # constant velocity trains nothing, so writes no run folder
    done.write_text(json.dumps(result, indent=2))
    return result


def departures(result: dict) -> list:
    """A row's departure cells for the table: predicted std, real std and correlation on each set ("-" where not
    measured; NaN, shown as a dash, where the prediction does not depart)."""
    cells = []
    for where in SETS:
        d = result[where].get("departure")
        cells += [d["predicted_std"], d["real_std"], d["correlation"]] if d else ["-"] * 3
    return cells


def goals(results: dict) -> list[str]:
    def rmse(row, where, horizon):
        return results[row][where]["rmse"][HIGHWAY.rmse_horizons.index(horizon)]

    lines = []
    if "swift_sim" in results and "constant_velocity" in results:
        for where in SETS:
            ratio = rmse("swift_sim", where, 5.0) / rmse("constant_velocity", where, 5.0)
            lines.append(f"- sim-trained SWIFT / constant velocity at 5 s on {where}: {ratio:.3f} (goal <= 1)")
    if "swift_finetuned" in results and "swift_real" in results:
        for horizon in (3.0, 4.0, 5.0):
            a, b = rmse("swift_finetuned", "us101_test", horizon), rmse("swift_real", "us101_test", horizon)
            lines.append(f"- fine-tuned SWIFT against US-101-only SWIFT at {horizon:g} s on us101_test: {a:.2f} vs "
                         f"{b:.2f} m ({'below' if a < b else 'not below'})")  # fmt: skip
    return lines


def main():
    p = parser(__doc__)
    p.add_argument("--rows", default=",".join(ROWS), help=f"comma-separated, of {', '.join(ROWS)}")
    p.add_argument("--drivers", default="us101", help="the driver calibration of the simulator: us101, none or a file")
    p.add_argument("--raw", default=str(SHARED / "ngsim" / "us101"), help="the US-101 raw files")
    p.add_argument("--commonroad", default=str(SHARED / "commonroad" / "US101"))
    add_cap_arguments(p)
    p.add_argument("--finetune-lr", type=float, default=3e-4, help="learning rate of the fine-tuning runs")
    args = p.parse_args()
    rows = selected(p, args.rows, ROWS, "rows")
    if args.quick:
        args.out = str(Path(args.out) / "quick")
    # a fine-tuned row needs its pretrained row first
    order = sorted(rows, key=lambda r: ROWS[r][1] == "finetuned")
    needed = [f"{ROWS[r][0]}_sim" for r in order if ROWS[r][1] == "finetuned"]
    order = list(dict.fromkeys([n for n in needed if n not in rows] + order))
    still = row_config("constant_velocity", args)
    sets = evaluation_sets(still, args)
    reference = run_model(still, Path(args.out) / "sim_to_real" / "constant_velocity")
    results = {row: run_row(row, sets, reference, args) for row in order}
    horizons = [f"{h:g} s" for h in HIGHWAY.rmse_horizons]
    parts = []
    for where in SETS:
        table = [[row, r["epochs"], f"{r['minutes']:.1f}", stopped_by(Path(args.out) / "sim_to_real" / row),
                  *(f"{v:.2f}" for v in r[where]["rmse"])] for row, r in results.items()]  # fmt: skip
        windows = next(iter(results.values()))[where]["n_windows"]
        parts += [f"RMSE (m) on {where} ({windows} windows, cut as the US-101 data):",
                  markdown_table(["row", "epochs", "minutes", "stopped by", *horizons], table)]  # fmt: skip
    parts += [f"Departure from constant velocity along the heading at {horizons[-1]}, predicted and real (std, m), and "
              "their correlation (- where the row's checkpoints were not at hand when it was measured):",
              markdown_table(["row", *(f"{where} {c}" for where in SETS for c in ("predicted", "real", "corr."))],
                             [[row, *departures(r)] for row, r in results.items()])]  # fmt: skip
    parts.append("\n".join(goals(results)))
    text = "\n\n".join(parts)
    print(text)
    result = {
        "rows": results,
        "calibration": args.drivers,
        "drivers": drivers(args.drivers),
        "quick": args.quick,
    }
    write(__file__, args.out, result, text)


if __name__ == "__main__":
    main()
