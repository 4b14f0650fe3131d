"""How much of NGSIM US-101's future the data on hand can tell: RMSE of direct least-squares predictors.

    python benchmarks/ngsim_predictability.py [--quick] [--raw DIR] [--epochs 60]

Issue 7 asks for SWIFT at <= 0.6 x constant velocity (CV) at 5 s. This script measures what a predictor
trained for exactly that metric reaches on the same windows (the shipped configuration ngsim: 3 s history, 5 s future
at 5 Hz, split 70/10/20 by vehicle): an MLP fitted by mean squared error (whose optimum is the conditional
mean, the RMSE-optimal prediction) to the offsets from CV, given (a) the target's own history and (b) that
plus the nearest ``--neighbours`` agents' states at t0 relative to the target. The epoch with the best
validation RMSE at 5 s is scored on the test split. If (b) ends near CV, the future is not in these
inputs, whatever the model. Also prints how many agents a scene holds. Writes ngsim_predictability.json.
"""

from __future__ import annotations

from swift_pyg.config import dataset_from_config, load_config, protocol
from swift_pyg.workflows.predictability import predictability

from _common import ngsim_parser, table, write


def main():
    p = ngsim_parser(__doc__)
    p.add_argument("--epochs", type=int, default=60)
    p.add_argument("--neighbours", type=int, default=8)
    args = p.parse_args()
    epochs = 3 if args.quick else args.epochs
    config = load_config("ngsim", [f"data.raw={args.raw}", f"data.root={args.root}"])
    splits = {name: dataset_from_config(config, name, log=False) for name in ("train", "val", "test")}
    result = predictability(splits, protocol(config), args.neighbours, epochs)
    results = result["rmse"]
    cv5 = results["constant_velocity"][-1]
    rows = [
        {
            "predictor": name,
            **{f"RMSE {h} s": f"{v:.2f}" for h, v in zip(result["horizons_s"], r)},
            "5 s / CV": f"{r[-1] / cv5:.2f}",
        }
        for name, r in results.items()
    ]
    print(table(rows, list(rows[0])))
    print(
        f"test windows {result['test_targets']}; agents per scene: mean {result['agents_per_scene']:.2f}, "
        f"share with the target alone {result['single_agent_share']:.2f}; 0.6 x CV at 5 s = {0.6 * cv5:.2f} m"
    )
    write(
        __file__,
        args.out,
        {
            "rmse": results,
            "departure_std": result["departure_std"],
            "n_test_windows": result["test_targets"],
            "epochs": epochs,
            "agents_per_scene_mean": result["agents_per_scene"],
            "single_agent_share": result["single_agent_share"],
            "quick": args.quick,
        },
    )


if __name__ == "__main__":
    main()
