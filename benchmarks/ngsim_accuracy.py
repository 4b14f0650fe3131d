"""SWIFT and the LSTM baseline trained on NGSIM US-101, against constant velocity, on the test split.

    python benchmarks/ngsim_accuracy.py [--quick] [--raw DIR] [--swift-minutes 20] [--lstm-minutes 10]

Trains each model with configs/ngsim.yaml (time-boxed by --*-minutes; the learning-rate schedule spans
--*-epochs), takes the checkpoint with the best validation loss, and prints RMSE at 1..5 s of all three on
the test split (split by vehicle, 70/10/20). Writes ngsim_accuracy.json (models -> {swift, lstm,
constant_velocity} -> rmse, n_test_windows, train_minutes) and the runs under <out>/ngsim_runs.
Goal (issue 7): SWIFT <= 0.6 x constant velocity at 5 s, and below the LSTM at every horizon from 2 s on.
"""

from __future__ import annotations

import shutil
import time
from pathlib import Path

from swift_pyg.train import evaluate, load_config, load_model, train
from swift_pyg.train.config import max_time, protocol, validate
from swift_pyg.train.datasets import dataset_from_config
from swift_pyg.train.fit import best_checkpoint
from swift_pyg.train.models import build_model

from _common import REPO, ngsim_parser, table, write


def main():
    p = ngsim_parser(__doc__)
    p.add_argument("--swift-minutes", type=float, default=20.0)
    p.add_argument("--lstm-minutes", type=float, default=10.0)
    p.add_argument("--swift-epochs", type=int, default=20)
    p.add_argument("--lstm-epochs", type=int, default=40)
    args = p.parse_args()
    if args.quick:
        args.swift_minutes, args.lstm_minutes, args.swift_epochs, args.lstm_epochs = 0.7, 0.3, 1, 1
    runs = Path(args.out) / "ngsim_runs"
    common = [f"data.raw={args.raw}", f"data.root={args.root}", "trainer.progress_bar=false"]
    results, minutes = {}, {}
    for name, budget, epochs in (
        ("swift", args.swift_minutes, args.swift_epochs),
        ("lstm", args.lstm_minutes, args.lstm_epochs),
    ):
        config = load_config(
            REPO / "configs" / "ngsim.yaml",
            [*common, f"trainer.max_epochs={epochs}", f"trainer.max_time={max_time(budget)}"],
        )
        if name == "lstm":
            config = validate({**config, "model": {"name": "lstm", "config": {"hidden": 64}}})
        shutil.rmtree(runs / name, ignore_errors=True)
        start = time.perf_counter()
        train(config, runs / name)
        minutes[name] = (time.perf_counter() - start) / 60
        model, _ = load_model(best_checkpoint(runs / name))
        test = dataset_from_config(config, "test", log=False)
        results[name] = evaluate(model, test, progress=True)
    results["constant_velocity"] = evaluate(build_model("constant_velocity", {}, protocol(config)), test)
    rows = [
        {
            "model": name,
            **{f"RMSE {h} s": f"{v:.2f}" for h, v in zip(r["horizons_s"], r["rmse"])},
            "train min": f"{minutes.get(name, 0):.1f}",
        }
        for name, r in results.items()
    ]
    print(table(rows, list(rows[0])))
    swift, lstm, cv = (results[k]["rmse"] for k in ("swift", "lstm", "constant_velocity"))
    print(
        f"goal: SWIFT 5 s {swift[4]:.2f} <= 0.6 x CV {0.6 * cv[4]:.2f}: {swift[4] <= 0.6 * cv[4]}; "
        f"SWIFT below LSTM from 2 s on: {all(s < m for s, m in zip(swift[1:], lstm[1:]))}"
    )
    write(
        __file__,
        args.out,
        {
            "models": results,
            "n_test_windows": results["constant_velocity"]["n_windows"],
            "train_minutes": minutes,
            "quick": args.quick,
        },
    )


if __name__ == "__main__":
    main()
