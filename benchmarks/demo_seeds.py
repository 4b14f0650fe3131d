"""The demo over several seeds: does SWIFT beat the LSTM at 5 s run after run (issue 18's demo goal)?

    python benchmarks/demo_seeds.py [--seeds 0,1,2,3,4] [--work DIR] [--out DIR] [--quick]

(``--quick``: the same code in about a minute per seed, under ``<out>/quick`` and ``<work>/quick``.)

Each seed runs ``swift-pyg demo --seed k`` (:func:`swift_pyg.workflows.demo.run_demo`: its own simulated traffic,
each model trained for its budget, run_demo's ``swift_minutes`` and ``lstm_minutes``) into ``<work>/seed<k>``, one
after another; its reports ``metrics.json`` / ``.md``, the command's wall time (``minutes.json``, data simulation
included) and each model's training budget and what it trained in it (``budgets.json``: minutes allowed, epochs
and minutes trained) are kept in ``<out>/demo_seeds/seed<k>/``. A seed kept there is skipped, so the list is built
over several sittings. Writes ``<out>/demo_seeds.json`` / ``.md``: RMSE at 5 s of the most probable mode per seed,
overall and in the synchronized and congested regimes, each model's budget, and how many runs have SWIFT ahead
(said to be under unequal budgets where they are).
"""

from __future__ import annotations

import inspect
import json
import shutil
import time
from pathlib import Path

from swift_pyg.report_io import markdown_table
from swift_pyg.workflows.demo import run_demo

from _common import REPO, parser, write

#: ``--quick``: the same code on a quarter of a simulated minute per regime and seconds of training.
QUICK = dict(minutes=0.25, swift_minutes=0.1, lstm_minutes=0.05, epochs=1, graph_scenes=20,
             overrides=("data.window.stride_sec=2",))  # fmt: skip
REGIMES = ("synchronized", "congested")
#: The models the demo trains, each for its own budget (``run_demo``'s ``<model>_minutes``, its defaults here).
TRAINED = ("swift", "lstm")
DEMO_DEFAULTS = inspect.signature(run_demo).parameters


def run_seed(seed: int, args) -> dict:
    """Run (or skip) the demo with ``seed``; its kept ``metrics.json`` and ``minutes``."""
    kept = Path(args.out) / "demo_seeds" / f"seed{seed}"
    if (kept / "metrics.json").is_file() and (kept / "minutes.json").is_file():
        print(f"seed {seed}: kept, skipped ({kept})")
    else:
        work = Path(args.work) / f"seed{seed}"
        shutil.rmtree(work, ignore_errors=True)  # a fresh demo: an interrupted one's runs are not reused
        options = QUICK if args.quick else {}
        start = time.perf_counter()
        run_demo(work, seed=seed, **options)
        minutes = (time.perf_counter() - start) / 60
        kept.mkdir(parents=True, exist_ok=True)
        for name in ("metrics.json", "metrics.md"):
            shutil.copy(work / name, kept / name)
        (kept / "minutes.json").write_text(json.dumps({"minutes": minutes}))
        (kept / "budgets.json").write_text(json.dumps(budgets(work, options), indent=2))
    metrics = json.loads((kept / "metrics.json").read_text())["models"]
    spent = json.loads((kept / "budgets.json").read_text()) if (kept / "budgets.json").is_file() else None
    return {"seed": seed, "minutes": json.loads((kept / "minutes.json").read_text())["minutes"], "models": metrics,
            "budgets": spent}  # fmt: skip


def budgets(work: Path, options: dict) -> dict:
    """Each trained model's budget (run_demo's minutes for it) and the epochs and minutes it trained in it."""
    allowed = {name: options.get(f"{name}_minutes", DEMO_DEFAULTS[f"{name}_minutes"].default) for name in TRAINED}
    trained = {name: json.loads((work / "runs" / name / "test.json").read_text()) for name in TRAINED}
    return {name: {"budget_minutes": allowed[name], "epochs": trained[name]["epochs"],
                   "minutes": trained[name]["minutes"]} for name in TRAINED}  # fmt: skip


def row(result: dict) -> dict:
    """RMSE at 5 s of each model overall and per regime, and whether SWIFT is ahead of the LSTM."""
    rmse = lambda model, regime=None: (  # noqa: E731
        result["models"][model] if regime is None else result["models"][model]["per_regime"][regime]
    )["rmse"][-1]
    return {
        "seed": result["seed"],
        "swift": rmse("swift"),
        "lstm": rmse("lstm"),
        "constant_velocity": rmse("constant_velocity"),
        "swift_over_lstm": rmse("swift") / rmse("lstm"),
        **{f"{m}_{r}": rmse(m, r) for m in ("swift", "lstm") for r in REGIMES},
        "swift_ahead": rmse("swift") < rmse("lstm"),
        "minutes": result["minutes"],
        "budgets": result["budgets"],
    }


def budget_cell(row: dict, model: str) -> str:
    """``budget min: epochs trained in minutes`` of a model, ``-`` for a seed kept before budgets were."""
    b = (row["budgets"] or {}).get(model)
    return "-" if b is None else f"{b['budget_minutes']:g}: {b['epochs']} in {b['minutes']:.1f}"


def markdown(rows: list[dict]) -> str:
    header = ["seed", "SWIFT", "LSTM", "constant velocity", "SWIFT / LSTM", "SWIFT synchronized / congested",
              "LSTM synchronized / congested", "SWIFT ahead", "SWIFT budget min: epochs in min",
              "LSTM budget min: epochs in min", "minutes"]  # fmt: skip
    body = [
        [r["seed"], f"{r['swift']:.2f}", f"{r['lstm']:.2f}", f"{r['constant_velocity']:.2f}",
         f"{r['swift_over_lstm']:.3f}", " / ".join(f"{r[f'swift_{g}']:.2f}" for g in REGIMES),
         " / ".join(f"{r[f'lstm_{g}']:.2f}" for g in REGIMES), "yes" if r["swift_ahead"] else "no",
         budget_cell(r, "swift"), budget_cell(r, "lstm"), f"{r['minutes']:.1f}"]
        for r in rows
    ]  # fmt: skip
    ahead = sum(r["swift_ahead"] for r in rows)
    equal = {(r["budgets"] or {}).get(m, {}).get("budget_minutes") for r in rows for m in TRAINED} - {None}
    return (
        "RMSE (m) at 5 s of the most probable mode, test split of each seed's simulated traffic; each model trained "
        "for its own wall-clock budget (min), the epochs it trained in it and the minutes it took:\n\n"
        + markdown_table(header, body)
        + f"\n\nSWIFT is ahead of the LSTM at 5 s in {ahead} of the {len(rows)} runs"
        + ("" if len(equal) <= 1 else ", under unequal budgets (see the budget columns)")
        + "."
    )


def main():
    p = parser(__doc__.splitlines()[0])
    p.add_argument("--seeds", default="0,1,2,3,4", help="comma-separated seeds")
    p.add_argument("--work", default=str(REPO / "runs" / "demo_seeds"), help="the demos' own output folders")
    args = p.parse_args()
    if args.quick:  # apart from the full runs, so that a full sitting never skips a quick seed
        args.out, args.work = str(Path(args.out) / "quick"), str(Path(args.work) / "quick")
    seeds = [int(s) for s in args.seeds.split(",") if s.strip()]
    rows = [row(run_seed(seed, args)) for seed in seeds]
    text = markdown(rows)
    print(text)
    write(__file__, args.out, {"quick": args.quick, "rows": rows}, text)


if __name__ == "__main__":
    main()
