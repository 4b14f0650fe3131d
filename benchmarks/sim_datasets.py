"""Why the two simulated datasets rank SWIFT and the LSTM differently: their drivers, traffic and predictability.

    python benchmarks/sim_datasets.py [--quick] [--epochs 60] [--datasets accuracy,experiments,us101]
        [--root DIR] [--out DIR]

The accuracy table trains on the uncalibrated drivers (``accuracy``: the configuration sim with
``data.options.drivers=null``), the experiments on drivers calibrated to US-101 (``experiments``: sim as shipped);
``human`` is sim with the human drivers fitted to US-101 (``data.options.drivers=us101_human``);
both :data:`MINUTES` simulated minutes per regime with a window every 2 s, data seed 0. For each, and for the
US-101 file cut by the shipped configuration ngsim (``us101``, the real reference):

* drivers: the car-following model, the acceleration noise, and the spread (coefficient of variation, std / mean)
  of each car-following parameter over :data:`DRIVER_SAMPLE` cars drawn from the population;
* traffic (test split): agents per scene, mean speed and spacing, the regime shares and where the spacing came
  from (:func:`swift_pyg.flow.report.regime_report`);
* predictability (:func:`swift_pyg.workflows.predictability.predictability`): constant velocity, the
  least-squares MLPs on the scored agent's own history and with its neighbours, and the spread of the real
  departure from constant velocity, at 1..5 s.

``commonroad`` is the CommonRoad US-101 scenes, cut as the US-101 file. ``--cut-as-us101``: the simulated
datasets' scenes cut as the US-101 file's are (one per target, its neighbours within
:data:`~swift_pyg.data.windows.NGSIM_NEIGHBOUR_RANGE`), so that the predictability of simulated and real windows
compares like with like. ``--transfer``: the MLPs fitted on each simulated dataset are also scored on the real
datasets among ``--datasets``, on the windows the sim-to-real table scores
(:data:`~swift_pyg.experiments.tables.SIM_TO_REAL_SETS`), with their departures from constant velocity at 5 s
(spread and correlation with the real one): whether what a predictor learns from the simulated windows holds on
real ones, whatever the model (with ``--cut-as-us101`` the neighbours' MLP sees neighbourhoods cut alike).
``--history-noise RHO``: the simulated sets' histories seen through a noisy sensor
(:class:`~swift_pyg.data.NoisyHistory` of level RHO, on every split), as real recordings' are. Each
dataset is cached where its configuration puts it, or under ``--root DIR/<name>``. Writes ``sim_datasets.json`` /
``.md``. ``--quick``: a quarter of a simulated minute and two MLP epochs.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from swift_pyg.config import dataset_from_config, load_config, protocol, regime_ovm
from swift_pyg.data import regime_scenarios
from swift_pyg.data.transforms import with_noisy_history
from swift_pyg.data.windows import NGSIM_NEIGHBOUR_RANGE
from swift_pyg.experiments.tables import SIM_TO_REAL_SETS
from swift_pyg.flow import REGIMES
from swift_pyg.flow.report import regime_report
from swift_pyg.report_io import markdown_table
from swift_pyg.workflows.predictability import PREDICTORS, predictability

from _common import REPO, parser, write

SHARED = REPO.parent / "shared" / "data"
NGSIM, COMMONROAD = SHARED / "ngsim" / "us101", SHARED / "commonroad" / "US101"
#: name -> (configuration, overrides); the simulated ones also get their minutes (``--quick``: a quarter)
DATASETS = {
    "accuracy": ("sim", ("data.window.stride_sec=2.0", "data.seed=0", "data.options.drivers=null")),
    "experiments": ("sim", ("data.window.stride_sec=2.0", "data.seed=0")),
    "human": ("sim", ("data.window.stride_sec=2.0", "data.seed=0", "data.options.drivers=us101_human")),
    "us101": ("ngsim", (f"data.raw={NGSIM}", "data.seed=0")),
    "commonroad": ("commonroad", (f"data.raw={COMMONROAD}", "data.seed=0")),  # per target, as NGSIM is cut
}
MINUTES, QUICK_MINUTES = 8, 0.25
#: ``--cut-as-us101``: the simulated scenes cut as the NGSIM loader cuts the US-101 file's.
CUT_AS_US101 = (f"data.window.neighbour_range={NGSIM_NEIGHBOUR_RANGE}", "data.window.scenes=per_target")
#: Cars drawn from a driver population for its spread.
DRIVER_SAMPLE = 10_000
#: The car-following parameters whose spread is reported, where a population draws them.
PARAMETERS = ("v0", "T", "a", "b", "s0")


def driver_spread(config: dict) -> dict:
    """The car-following model, acceleration noise and each parameter's coefficient of variation over the cars
    of the simulated dataset ``config`` describes."""
    scenario = regime_scenarios(drivers=config["data"]["options"].get("drivers"))["free"]
    drawn = scenario.drivers.sample(np.random.default_rng(0), DRIVER_SAMPLE)
    car = drawn["cls"] != 3
    spread = {name: float(drawn[name][car].std() / abs(drawn[name][car].mean())) for name in PARAMETERS}
    return {"model": scenario.car_following, "acceleration_noise": list(scenario.acceleration_noise),
            "coefficient_of_variation": spread}  # fmt: skip


def simulated(name: str) -> bool:
    return DATASETS[name][0] == "sim"


def splits_of(name: str, args) -> tuple[dict, dict]:
    """The configuration of dataset ``name`` and its train / val / test splits."""
    base, overrides = DATASETS[name]
    simulation = [f"data.options.minutes={QUICK_MINUTES if args.quick else MINUTES}"] if simulated(name) else []
    simulation += list(CUT_AS_US101) if simulated(name) and args.cut_as_us101 else []
    root = [f"data.root={Path(args.root) / name}"] if args.root else []
    config = load_config(base, [*overrides, *simulation, *root])
    noise = args.history_noise if simulated(name) else 0.0
    splits = {split: dataset_from_config(config, split, log=False) for split in ("train", "val", "test")}
    return config, {split: with_noisy_history(dataset, noise) for split, dataset in splits.items()}


def transfer_sets(real: dict) -> dict:
    """The windows of the real datasets ``real`` (name -> (configuration, splits)) that the sim-to-real table scores,
    by its names (a split not built yet, ``all``, read from the configuration's cache)."""
    sets = {}
    for where, location, split in SIM_TO_REAL_SETS:
        if location in real:
            config, splits = real[location]
            sets[where] = splits[split] if split in splits else dataset_from_config(config, split, log=False)
    return sets


def measure(name: str, config: dict, splits: dict, args, transfer: dict | None) -> dict:
    traffic = regime_report(splits["test"], name, regime_ovm(config), progress=False).result["groups"]["overall"]
    epochs = 2 if args.quick else args.epochs
    return {
        "drivers": driver_spread(config) if simulated(name) else None,
        "traffic": traffic,
        "predictability": predictability(splits, protocol(config), epochs=epochs, transfer=transfer),
    }


def markdown(results: dict) -> str:
    names = list(results)
    horizons = next(iter(results.values()))["predictability"]["horizons_s"]
    cell = lambda values: " / ".join(f"{v:.2f}" for v in values)  # noqa: E731
    drivers = lambda label, value: [label] + [value(r["drivers"]) if r["drivers"] else "-"  # noqa: E731
                                              for r in results.values()]  # fmt: skip
    rows = [drivers("car-following model", lambda d: d["model"])]
    rows += [drivers(f"spread of {p} (std / mean)", lambda d, p=p: f"{d['coefficient_of_variation'][p]:.2f}")
             for p in PARAMETERS]  # fmt: skip
    rows.append(drivers("acceleration noise (sigma, tau)", lambda d: cell(d["acceleration_noise"]) or "none"))
    t = {name: r["traffic"] for name, r in results.items()}
    p = {name: r["predictability"] for name, r in results.items()}
    rows += [
        ["test targets"] + [str(p[n]["test_targets"]) for n in names],
        ["agents per scene"] + [f"{p[n]['agents_per_scene']:.1f}" for n in names],
        ["mean speed (m/s)"] + [f"{t[n]['mean_speed']:.1f}" for n in names],
        ["mean spacing (m)"] + [f"{t[n]['mean_spacing']:.1f}" for n in names],
        ["regimes free / synchronized / congested (%)"]
        + [" / ".join(f"{100 * t[n][f'{g}_share']:.0f}" for g in REGIMES) for n in names],
        ["spacing from"]
        + [
            ", ".join(f"{k} {100 * v:.0f} %" for k, v in t[n]["spacing_source_shares"].items()) for n in names
        ],  # fmt: skip
    ]
    rows += [[f"RMSE {predictor} (m, {' / '.join(f'{h:g}' for h in horizons)} s)"]
             + [cell(p[n]["rmse"][predictor]) for n in names] for predictor in PREDICTORS]  # fmt: skip
    rows += [
        ["MLP with neighbours / CV at 5 s"]
        + [f"{p[n]['rmse']['mlp_with_neighbours'][-1] / p[n]['rmse']['constant_velocity'][-1]:.2f}" for n in names],
        ["neighbours' gain over own history at 5 s (m)"]
        + [f"{p[n]['rmse']['mlp_own'][-1] - p[n]['rmse']['mlp_with_neighbours'][-1]:.2f}" for n in names],
        [f"real departure from CV, std (m, {' / '.join(f'{h:g}' for h in horizons)} s)"]
        + [cell(p[n]["departure_std"]) for n in names],
    ]
    return "\n\n".join([markdown_table(["", *names], rows), transfer_table(p, horizons[-1])])


def transfer_table(predictability: dict, horizon: float) -> str:
    """The MLPs fitted on each dataset scored on other windows (``--transfer``), at the last horizon; empty
    without any."""
    rows = []
    for name, result in predictability.items():
        for where, there in result["transfer"].items():
            cv = there["rmse"]["constant_velocity"][-1]
            fitted = [f"{there['rmse'][m][-1]:.2f} ({there['rmse'][m][-1] / cv:.2f}x)" for m in PREDICTORS[1:]]
            departures = [there["departure"][m] for m in PREDICTORS[1:]]
            spread = " / ".join(f"{d['predicted_std']:.2f}" for d in departures)
            rows.append([name, where, there["test_targets"], f"{cv:.2f}", *fitted,
                         f"{spread} ({there['departure_std'][-1]:.2f})",
                         " / ".join(f"{d['correlation']:.2f}" for d in departures)])  # fmt: skip
    if not rows:
        return ""
    columns = ["fitted on", "scored on", "targets", "CV", *PREDICTORS[1:],
               "departure std own / with neighbours (real)", "correlation own / with neighbours"]  # fmt: skip
    heading = f"The MLPs fitted on each simulated set, scored on real windows, at {horizon:g} s (RMSE m, x CV):\n\n"
    return heading + markdown_table(columns, rows)


def main():
    p = parser(__doc__.splitlines()[0])
    p.add_argument("--epochs", type=int, default=60, help="MLP epochs (the best validation epoch is scored)")
    p.add_argument("--datasets", default=",".join(DATASETS), help=f"comma-separated, of {list(DATASETS)}")
    p.add_argument("--cut-as-us101", action="store_true", help="cut the simulated scenes as the US-101 file's")
    p.add_argument("--root", default=None, help="cache each dataset in ROOT/<name> (default: its configuration's)")
    p.add_argument("--transfer", action="store_true", help="score the simulated sets' MLPs on the real sets too")
    p.add_argument("--history-noise", type=float, default=0.0, help="NoisyHistory's rho on the simulated histories")
    args = p.parse_args()
    names = [n for n in args.datasets.split(",") if n]
    unknown = sorted(set(names) - set(DATASETS))
    if unknown:
        raise SystemExit(f"unknown dataset(s) {unknown}: of {list(DATASETS)}")
    built = {name: splits_of(name, args) for name in names}
    real = {name: built[name] for name in names if not simulated(name)}
    transfer = transfer_sets(real) if args.transfer else {}
    if args.transfer and not transfer:
        raise SystemExit(f"--transfer: name a real dataset in --datasets, of {sorted(set(DATASETS) - set(real))}")
    results = {}
    for name, (config, splits) in built.items():
        print(f"{name}: measuring", flush=True)
        results[name] = measure(name, config, splits, args, None if name in real else transfer)
    text = markdown(results)
    print(text)
    write(__file__, args.out, {"quick": args.quick, "epochs": args.epochs, "cut_as_us101": args.cut_as_us101,
                               "history_noise": args.history_noise, "results": results}, text)  # fmt: skip


if __name__ == "__main__":
    main()
