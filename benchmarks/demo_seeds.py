"""The demo over several seeds: does SWIFT beat the LSTM at 5 s run after run (issue 18's demo goal)?

    python benchmarks/demo_seeds.py [--seeds 0,1,2,3,4] [--work DIR] [--out DIR] [--quick]

(``--quick``: the same code in about a minute per seed, under ``<out>/quick`` and ``<work>/quick``.)

Each seed runs ``swift-pyg demo --seed k`` (:func:`swift_pyg.workflows.demo.run_demo`: its own simulated traffic,
SWIFT and the LSTM trained under the same budget, run_demo's ``train_minutes`` and ``epochs``) into
``<work>/seed<k>``, one after another; its reports ``metrics.json`` / ``.md``, the command's wall time
(``minutes.json``, data simulation included) and each model's training budget and what it trained in it
(``budgets.json``: minutes and epochs allowed, epochs and minutes trained) are kept in ``<out>/demo_seeds/seed<k>/``.
A seed kept there under today's budget is skipped, so the list is built over several sittings; one kept under
another budget is run again. Writes ``<out>/demo_seeds.json`` / ``.md``: RMSE at 5 s of the most probable mode per seed,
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
from swift_pyg.workflows.demo import TRAINED, run_demo

from _common import REPO, parser, write

#: ``--quick``: the same code on a quarter of a simulated minute per regime and seconds of training.
QUICK = dict(minutes=0.25, train_minutes=0.1, epochs=1, graph_scenes=20, overrides=("data.window.stride_sec=2",))
REGIMES = ("synchronized", "congested")
DEMO_DEFAULTS = inspect.signature(run_demo).parameters


def run_seed(seed: int, args) -> dict:
    """Run (or skip) the demo with ``seed``; its kept ``metrics.json`` and ``minutes``."""
    kept = Path(args.out) / "demo_seeds" / f"seed{seed}"
    options = QUICK if args.quick else {}
    if kept_under(kept, allowed(options)):
        print(f"seed {seed}: kept, skipped ({kept})")
    else:
        work = Path(args.work) / f"seed{seed}"
        shutil.rmtree(work, ignore_errors=True)  # a fresh demo: an interrupted one's runs are not reused
        start = time.perf_counter()
        run_demo(work, seed=seed, **options)
        minutes = (time.perf_counter() - start) / 60
        kept.mkdir(parents=True, exist_ok=True)
        for name in ("metrics.json", "metrics.md"):
            shutil.copy(work / name, kept / name)
        (kept / "minutes.json").write_text(json.dumps({"minutes": minutes}))
        (kept / "budgets.json").write_text(json.dumps(budgets(work, options), indent=2))
    metrics = json.loads((kept / "metrics.json").read_text())["models"]
    spent = json.loads((kept / "budgets.json").read_text())
    return {"seed": seed, "minutes": json.loads((kept / "minutes.json").read_text())["minutes"], "models": metrics,
            "budgets": spent}  # fmt: skip


def allowed(options: dict) -> dict:
    """The budget every trained model gets: run_demo's ``train_minutes`` and ``epochs`` (its defaults unless
    ``options`` name them)."""
    return {key: options.get(arg, DEMO_DEFAULTS[arg].default)
            for key, arg in (("budget_minutes", "train_minutes"), ("budget_epochs", "epochs"))}  # fmt: skip


def kept_under(kept: Path, budget: dict) -> bool:
    """Whether ``kept`` holds a seed's reports trained under ``budget`` (by every model)."""
    files = [kept / name for name in ("metrics.json", "minutes.json", "budgets.json")]
    if not all(f.is_file() for f in files):
        return False
    spent = json.loads(files[2].read_text())
    return all({k: spent.get(name, {}).get(k) for k in budget} == budget for name in TRAINED)


def budgets(work: Path, options: dict) -> dict:
    """Each trained model's budget (minutes and epochs allowed) and the epochs and minutes it trained in it."""
    trained = {name: json.loads((work / "runs" / name / "test.json").read_text()) for name in TRAINED}
    return {name: {**allowed(options), "epochs": trained[name]["epochs"], "minutes": trained[name]["minutes"]}
            for name in TRAINED}  # fmt: skip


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
    """``epochs trained in minutes`` of a model."""
    b = row["budgets"][model]
    return f"{b['epochs']} in {b['minutes']:.1f}"


def markdown(rows: list[dict], budget: dict) -> str:
    header = ["seed", "SWIFT", "LSTM", "constant velocity", "SWIFT / LSTM", "SWIFT synchronized / congested",
              "LSTM synchronized / congested", "SWIFT ahead", "SWIFT epochs in min", "LSTM epochs in min",
              "minutes"]  # fmt: skip
    body = [
        [r["seed"], f"{r['swift']:.2f}", f"{r['lstm']:.2f}", f"{r['constant_velocity']:.2f}",
         f"{r['swift_over_lstm']:.3f}", " / ".join(f"{r[f'swift_{g}']:.2f}" for g in REGIMES),
         " / ".join(f"{r[f'lstm_{g}']:.2f}" for g in REGIMES), "yes" if r["swift_ahead"] else "no",
         budget_cell(r, "swift"), budget_cell(r, "lstm"), f"{r['minutes']:.1f}"]
        for r in rows
    ]  # fmt: skip
    ahead = sum(r["swift_ahead"] for r in rows)
    return (
        "RMSE (m) at 5 s of the most probable mode, test split of each seed's simulated traffic. SWIFT and the LSTM "
        f"under the same budget: at most {budget['budget_minutes']:g} min of training or "
        f"{budget['budget_epochs']} epochs, whichever ends first; the epochs each trained and the minutes they "
        "took, and the whole command's minutes (simulation and evaluation included):\n\n"
        + markdown_table(header, body)
        + f"\n\nSWIFT is ahead of the LSTM at 5 s in {ahead} of the {len(rows)} runs."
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
    budget = allowed(QUICK if args.quick else {})
    text = markdown(rows, budget)
    print(text)
    write(__file__, args.out, {"quick": args.quick, "budget": budget, "rows": rows}, text)


if __name__ == "__main__":
    main()
