"""Constant-velocity RMSE at 1..5 s on the test split of real NGSIM US-101 (../shared/data/ngsim/us101).

    python benchmarks/baselines.py [--raw DIR] [--quick] [--out DIR]

Writes baselines.json (dataset, split, n_windows, rmse: five floats in metres, and the variants) and
baselines.png (RMSE over the horizon).
"""

from __future__ import annotations

import tempfile
import time
from pathlib import Path

from swift_pyg.data import NGSIM
from swift_pyg.models import ConstantVelocity
from swift_pyg.train import evaluate
from swift_pyg.viz.backend import subplots

from _common import ngsim_parser, table, write

QUICK_FILE = "trajectories-0820am-0835am.txt"


def main():
    p = ngsim_parser(__doc__, root=None)
    args = p.parse_args()
    raw = Path(args.raw)
    if not raw.is_dir():
        raise SystemExit(f"no NGSIM folder at {raw}; pass --raw")
    with tempfile.TemporaryDirectory() as tmp:
        if args.quick:
            (Path(tmp) / "raw").mkdir()
            (Path(tmp) / "raw" / QUICK_FILE).symlink_to(raw / QUICK_FILE)
            raw = Path(tmp) / "raw"
        start = time.perf_counter()
        test = NGSIM(args.root or tmp, "test", raw_dir=str(raw), log=False)
        prepare_s = time.perf_counter() - start
        variants = {
            "last velocity": ConstantVelocity(),
            "mean velocity, last 0.4 s": ConstantVelocity(velocity_steps=2),
            "mean velocity, last 1 s": ConstantVelocity(velocity_steps=5),
        }
        results = {name: evaluate(model, test) for name, model in variants.items()}
    rows = [
        {
            "model": name,
            "windows": r["n_windows"],
            **{f"{h} s": f"{v:.2f}" for h, v in zip(r["horizons_s"], r["rmse"])},
            "minADE": f"{r['min_ade']:.2f}",
            "minFDE": f"{r['min_fde']:.2f}",
        }
        for name, r in results.items()
    ]
    print(
        f"NGSIM US-101 ({raw}), test split, {test.report['kept_windows']} windows in all, prepared in {prepare_s:.1f} s"
    )
    print(table(rows, list(rows[0])))
    print("published constant-velocity RMSE on full NGSIM (CS-LSTM paper): 0.73 / 1.78 / 3.13 / 4.78 / 6.68 m")
    main_result = results["last velocity"]
    path = write(
        __file__,
        args.out,
        {
            "dataset": "ngsim-us101" + ("-quick" if args.quick else ""),
            "split": "test",
            "model": "constant velocity",
            "n_windows": main_result["n_windows"],
            "rmse": main_result["rmse"],
            "horizons_s": main_result["horizons_s"],
            "variants": results,
            "report": test.report,
            "prepare_seconds": prepare_s,
        },
    )
    fig, ax = subplots(figsize=(5, 3.5))
    for name, r in results.items():
        ax.plot(r["horizons_s"], r["rmse"], marker="o", label=name)
    ax.plot([1, 2, 3, 4, 5], [0.73, 1.78, 3.13, 4.78, 6.68], "k--", label="published CV, full NGSIM")
    ax.set(xlabel="horizon (s)", ylabel="RMSE (m)", title="constant velocity, NGSIM US-101 test split")
    ax.legend()
    fig.tight_layout()
    fig.savefig(path.with_suffix(".png"), dpi=110)


if __name__ == "__main__":
    main()
