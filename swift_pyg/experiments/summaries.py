"""What the accuracy and sim-to-real tables report beyond their cells: per model the mean and spread over seeds,
per regime, the learned graph, the ratios to the baselines, each SWIFT variant against SWIFT, time to accuracy and
the learning curves (accuracy); the departures from constant velocity and the goals (sim-to-real).

Each summary is ``summary(results, plan) -> (Markdown parts, JSON fields)`` over the runner's cell results
(``row``, ``run``, ``epochs``, ``minutes``, ``curve``, ``metrics``)."""

from __future__ import annotations

from pathlib import Path

from ..report_io import markdown_table
from ..runs.folders import mean_spread, stopped_by
from ..train.evaluate import GRAPH_FIELDS
from ..viz.backend import subplots

#: The SWIFT rows measured against the baselines: SWIFT as the paper gives it (six modes) and with one mode, the
#: like-for-like comparison with the single-trajectory baselines for RMSE.
HEADLINE = ("swift", "swift_one_mode")
#: The horizon of the headline numbers (s).
HEADLINE_HORIZON = 5.0
#: The fields of a cell's ``departure`` (``evaluate``'s), averaged over seeds like the RMSE.
DEPARTURE_FIELDS = ("predicted_std", "real_std", "correlation")


def _at(metrics: dict, horizon: float = HEADLINE_HORIZON):
    """The RMSE at ``horizon`` of a cell's metrics, or its (mean, spread) in a summarised group."""
    return metrics["rmse"][metrics["horizons_s"].index(horizon)]


def _stat(mean_and_spread: tuple[float, float], seeds: int) -> str:
    mean, spread = mean_and_spread
    return f"{mean:.2f}" + (f" ± {spread:.2f}" if seeds > 1 else "")


def _cell(values: list[float]) -> str:
    return _stat(mean_spread(values), len(values))


def runs_by_model(results: list[dict]) -> dict[str, list[dict]]:
    """The accuracy cells by model, one entry per seed: its epochs, minutes, curve, why it stopped, and its
    metrics on each evaluated set (``test`` and each ``evaluate_on`` location)."""
    models: dict[str, dict[str, dict]] = {}
    for r in results:
        model, seed, where = r["row"]
        entry = models.setdefault(model, {}).setdefault(seed, {
            "seed": int(seed), "epochs": r["epochs"], "minutes": r["minutes"], "curve": r["curve"],
            "stopped_by": stopped_by(r["run"]), "sets": {}})  # fmt: skip
        entry["sets"][where] = r["metrics"]
    return {model: list(seeds.values()) for model, seeds in models.items()}


def _group_summary(metrics: list[dict]) -> dict:
    out = {
        "n_windows": metrics[0]["n_windows"],
        "rmse": [mean_spread([m["rmse"][i] for m in metrics]) for i in range(len(metrics[0]["rmse"]))],
        "horizons_s": metrics[0]["horizons_s"],
        "min_ade": mean_spread([m["min_ade"] for m in metrics]),
        "min_fde": mean_spread([m["min_fde"] for m in metrics]),
    }
    graphs = [m["graph"] for m in metrics if "graph" in m]
    if graphs:
        out.update(graph={f: mean_spread([g[f] for g in graphs]) for f in GRAPH_FIELDS}, graph_seeds=len(graphs))
    if all("departure" in m for m in metrics):
        out["departure"] = {f: mean_spread([m["departure"][f] for m in metrics]) for f in DEPARTURE_FIELDS}
    return out


def summarise(runs: dict[str, list[dict]]) -> dict:
    """Per model: seeds, epochs, minutes, why each run stopped, and per evaluated set the mean and spread of every
    metric, overall and per regime (regimes every seed has)."""
    table = {}
    for model, seeds in runs.items():
        entry = {k: [s[k] for s in seeds] for k in ("seed", "epochs", "minutes", "stopped_by")}
        for where in seeds[0]["sets"]:
            if not all(where in s["sets"] for s in seeds):
                continue
            metrics = [s["sets"][where] for s in seeds]
            groups = {"overall": metrics}
            for regime in metrics[0].get("per_regime", {}):
                if all(regime in m.get("per_regime", {}) for m in metrics):
                    groups[regime] = [m["per_regime"][regime] for m in metrics]
            entry[where] = {group: _group_summary(ms) for group, ms in groups.items()}
        table[model] = entry
    return table


def time_to_accuracy(runs: dict[str, list[dict]]) -> dict | None:
    """The training minutes at which each run of the :data:`HEADLINE` rows first reaches the LSTM's best
    validation RMSE at 5 s (mean over the LSTM's seeds): ``{model: {"seed<k>": minutes or None}}`` (None: it
    never does); None without LSTM runs."""
    lstm = [r for r in runs.get("lstm", []) if r["curve"]]
    if not lstm:
        return None
    target = sum(min(c["val_rmse_5s"] for c in r["curve"]) for r in lstm) / len(lstm)
    reached = {}
    for model in (m for m in HEADLINE if runs.get(m)):
        hits = {
            f"seed{r['seed']}": [c["minutes"] for c in r["curve"] if c["val_rmse_5s"] <= target] for r in runs[model]
        }
        reached[model] = {seed: h[0] if h else None for seed, h in hits.items()}
    return {"lstm_best_val_rmse_5s": target, "minutes": reached}


def ratios(table: dict) -> dict:
    """Each :data:`HEADLINE` row's test RMSE at 5 s over the LSTM's and constant velocity's, overall and per
    regime: ``{model: {baseline: {group: ratio}}}``."""
    out = {}
    for model in (m for m in HEADLINE if "test" in table.get(m, {})):
        ours = table[model]["test"]
        out[model] = {}
        for other in ("lstm", "constant_velocity"):
            theirs = table.get(other, {}).get("test", {})
            out[model][other] = {g: _at(ours[g])[0] / _at(theirs[g])[0] for g in ours if g in theirs}
    return out


def against_swift(table: dict) -> dict:
    """Every other SWIFT row (ablations, training choices) against full SWIFT at 5 s on the test split: its RMSE,
    the difference, and its verdict against SWIFT's seed-to-seed spread (half the range): ``worse`` or ``better``
    beyond it, ``equal`` within it; ``one seed`` where SWIFT has a single seed, hence no spread to judge by."""
    if "test" not in table.get("swift", {}):
        return {}
    mean, spread = _at(table["swift"]["test"]["overall"])
    seeds = len(table["swift"]["seed"])
    out = {}
    for model, e in table.items():
        if model.startswith("swift_") and "test" in e:
            value = _at(e["test"]["overall"])[0]
            verdict = "worse" if value - mean > spread else "better" if mean - value > spread else "equal"
            verdict = verdict if seeds > 1 else "one seed"
            out[model] = {"rmse_5s": value, "swift": mean, "swift_spread": spread, "difference": value - mean,
                          "against_spread": verdict}  # fmt: skip
    return out


def at_equal_epochs(runs: dict[str, list[dict]]) -> dict:
    """The SWIFT rows' best validation RMSE at 5 s within the same number of epochs, the fewest any of their runs
    trained (mean and spread over seeds): under a wall-clock cap, runs on machines of different pace train
    different epochs, and this compares them at equal training instead. {} without SWIFT learning curves."""
    rows = {m: [r["curve"] for r in seeds if r["curve"]] for m, seeds in runs.items() if m.startswith("swift")}
    rows = {m: curves for m, curves in rows.items() if curves}
    if not rows:
        return {}
    epoch = min(len(c) for curves in rows.values() for c in curves)
    best = {m: [min(e["val_rmse_5s"] for e in c[:epoch]) for c in curves] for m, curves in rows.items()}
    return {"epoch": epoch, "best_val_rmse_5s": {m: mean_spread(v) for m, v in best.items()},
            "seeds": {m: len(v) for m, v in best.items()}}  # fmt: skip


def _model_table(table: dict) -> str:
    horizons = None
    rows = []
    for model, e in table.items():
        if "test" not in e:
            continue
        t = e["test"]["overall"]
        horizons = horizons or [f"{h:g} s" for h in t["horizons_s"]]
        seeds, pace = len(e["seed"]), [m / n for m, n in zip(e["minutes"], e["epochs"]) if n]
        rows.append([model, seeds, _cell(e["epochs"]), _cell(e["minutes"]), _cell(pace) if pace else "-",
                     ", ".join(e["stopped_by"]), *(_stat(v, seeds) for v in t["rmse"]), f"{t['min_ade'][0]:.2f}",
                     f"{t['min_fde'][0]:.2f}"])  # fmt: skip
    header = ["model", "seeds", "epochs", "minutes", "min/epoch", "stopped by", *(horizons or []), "minADE", "minFDE"]
    return markdown_table(header, rows)


def _regime_table(table: dict) -> list[str]:
    groups = sorted({g for e in table.values() for g in e.get("test", {})} - {"overall"})
    if not groups:
        return []
    windows = {g: e["test"][g]["n_windows"] for e in table.values() for g in e.get("test", {})}
    rows = [[model] + [_stat(e["test"][g]["rmse"][-1], len(e["seed"])) if g in e["test"] else "–" for g in groups]
            for model, e in table.items() if "test" in e]  # fmt: skip
    return [f"RMSE at {HEADLINE_HORIZON:g} s per flow regime (test windows in brackets).",
            markdown_table(["model"] + [f"{g} ({windows[g]})" for g in groups], rows)]  # fmt: skip


def _graph_table(table: dict) -> list[str]:
    graphs = {m: e["test"]["overall"] for m, e in table.items() if "graph" in e.get("test", {}).get("overall", {})}
    if not graphs:
        return []
    rows = [[m, t["graph_seeds"], *(_stat(t["graph"][f], t["graph_seeds"]) for f in GRAPH_FIELDS)]
            for m, t in graphs.items()]  # fmt: skip
    return ["The interaction graph on the test split (self-loops left out; precision and recall against E_op; the "
            "Flow Regime Encoder's mean alpha, beta, gamma, or the fixed values without it).",
            markdown_table(["model", "seeds", *GRAPH_FIELDS], rows)]  # fmt: skip


def _other_sets(table: dict, plan) -> list[str]:
    parts = []
    for where in plan.evaluate_on:
        rows = [[m, *(_stat(v, len(e["seed"])) for v in e[where]["overall"]["rmse"])] for m, e in table.items()
                if where in e]  # fmt: skip
        if rows:
            horizons = [
                f"{h:g} s" for h in next(e[where] for e in table.values() if where in e)["overall"]["horizons_s"]
            ]
            parts += [f"Every window of location {where!r} (cut as the training data).",
                      markdown_table(["model", *horizons], rows)]  # fmt: skip
    return parts


def _lines(ratio: dict, versus: dict, equal: dict, tta: dict | None, table: dict) -> list[str]:
    parts = []
    lines = [f"- {m} / {o} at {HEADLINE_HORIZON:g} s: " + ", ".join(f"{g} {v:.3f}" for g, v in r.items())
             for m, others in ratio.items() for o, r in others.items() if r]  # fmt: skip
    if lines:
        parts.append("\n".join(lines))
    if versus:
        seeds = len(table["swift"]["seed"])
        spread = "over {seeds} seeds" if seeds > 1 else "one SWIFT seed, no spread"
        parts.append("\n".join(
            f"- {m}: {v['rmse_5s']:.2f} m at {HEADLINE_HORIZON:g} s, {v['difference']:+.2f} m against SWIFT's "
            f"{v['swift']:.2f} (spread ± {v['swift_spread']:.2f}, {spread.format(seeds=seeds)}): "
            + {"worse": "worse, beyond the spread", "better": "better, beyond the spread",
               "equal": "equal, within the spread", "one seed": "no verdict"}[v["against_spread"]]
            for m, v in versus.items()))  # fmt: skip
    if equal:
        best = ", ".join(f"{m} {_stat(v, equal['seeds'][m])}" for m, v in equal["best_val_rmse_5s"].items())
        parts.append(
            f"- Best validation RMSE at 5 s within {equal['epoch']} epochs (the fewest of any SWIFT run): {best}"
        )
    if tta is not None:
        target = tta["lstm_best_val_rmse_5s"]
        parts.append("\n".join(
            f"- Time to accuracy: {m} reaches the LSTM's best validation RMSE at 5 s ({target:.2f} m) after "
            + ", ".join(f"{k}: {'never' if v is None else f'{v:.1f} min'}" for k, v in seeds.items())
            + " of training." for m, seeds in tta["minutes"].items()))  # fmt: skip
    return parts


def plot_curves(runs: dict[str, list[dict]], table: dict, path: Path, title: str) -> None:
    """Validation RMSE at 5 s against epochs and against training minutes, one line per run; constant velocity's
    test RMSE as a reference line."""
    fig, axes = subplots(1, 2, figsize=(12, 4.5), sharey=True)
    for model, seeds in runs.items():
        for r in seeds:
            if r["curve"]:
                rmse = [c["val_rmse_5s"] for c in r["curve"]]
                line = axes[0].plot(
                    [c["epoch"] for c in r["curve"]], rmse, marker=".", label=f"{model} (seed {r['seed']})"
                )
                axes[1].plot([c["minutes"] for c in r["curve"]], rmse, marker=".", color=line[0].get_color())
    if "test" in table.get("constant_velocity", {}):
        for ax in axes:
            ax.axhline(_at(table["constant_velocity"]["test"]["overall"])[0], color="grey", linestyle="--",
                       label="constant velocity (test)")  # fmt: skip
    axes[0].set(xlabel="epoch", ylabel="validation RMSE at 5 s (m)", title=title)
    axes[1].set(xlabel="training minutes")
    axes[0].legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(path, dpi=120)


def accuracy_summary(results: list[dict], plan) -> tuple[list[str], dict]:
    """The accuracy table's summary (see the module docstring); draws ``<out>/accuracy.png``."""
    runs = runs_by_model(results)
    table = summarise(runs)
    ratio, versus, equal, tta = ratios(table), against_swift(table), at_equal_epochs(runs), time_to_accuracy(runs)
    plot = Path(plan.out) / "accuracy.png"
    plot_curves(runs, table, plot, "accuracy")
    parts = [
        "Per model, mean ± half the range over seeds; min/epoch is each run's training minutes per epoch, the pace of "
        "the machine it ran on (under a wall-clock cap, a slower machine trains fewer epochs).",
        _model_table(table), *_regime_table(table), *_graph_table(table), *_other_sets(table, plan),
        *_lines(ratio, versus, equal, tta, table), f"Learning curves: {plot.name}.",
    ]  # fmt: skip
    return parts, {"table": table, "ratios_at_5s": ratio, "against_swift": versus, "at_equal_epochs": equal,
                   "time_to_accuracy": tta}  # fmt: skip


def sim_to_real_summary(results: list[dict], plan) -> tuple[list[str], dict]:
    """The sim-to-real table's summary: per row the mean and spread over its seeds of the RMSE and of the departures
    from constant velocity on each set, and the goals on the means (sim-trained SWIFT at or below constant velocity
    at 5 s; fine-tuned SWIFT below SWIFT trained on the real data alone at 3, 4 and 5 s on the first set)."""
    by_row: dict[str, dict[str, list[dict]]] = {}
    seeds: dict[str, dict[str, dict]] = {}  # per row and seed: how its run trained
    for r in results:
        row, seed, where = r["row"]
        by_row.setdefault(row, {}).setdefault(where, []).append(r["metrics"])
        seeds.setdefault(row, {})[seed] = {"epochs": r["epochs"], "minutes": r["minutes"],
                                           "stopped_by": stopped_by(r["run"])}  # fmt: skip
    sets = list(dict.fromkeys(r["row"][2] for r in results))
    table = {row: {where: _group_summary(ms) for where, ms in per_set.items()} for row, per_set in by_row.items()}
    columns = (("epochs", str), ("minutes", "{:.1f}".format), ("stopped_by", str))
    training = [[row, ", ".join(seeds[row]), *(", ".join(shown(t[key]) for t in seeds[row].values())
                                                for key, shown in columns)] for row in table]  # fmt: skip
    parts = ["Training per row, seed by seed.",
             markdown_table(["row", "seeds", "epochs", "minutes", "stopped by"], training)]  # fmt: skip
    for where in sets:
        rows = [[row, len(seeds[row]), *(_stat(v, len(seeds[row])) for v in t[where]["rmse"])]
                for row, t in table.items() if where in t]  # fmt: skip
        horizons = next(t[where]["horizons_s"] for t in table.values() if where in t)
        parts += [f"RMSE (m) on {where}, mean ± half the range over each row's seeds.",
                  markdown_table(["row", "seeds", *(f"{h:g} s" for h in horizons)], rows)]  # fmt: skip
    dash = ["-"] * len(DEPARTURE_FIELDS)
    rows = [[row, len(seeds[row]), *(v for where in sets for v in (
        [_stat(t[where]["departure"][f], len(seeds[row])) for f in DEPARTURE_FIELDS]
        if "departure" in t.get(where, {}) else dash))] for row, t in table.items()]  # fmt: skip
    parts += ["Departure from constant velocity along the heading at the last horizon, predicted and real (std, m), "
              "and their correlation, mean ± half the range over seeds.",
              markdown_table(["row", "seeds", *(f"{w} {c}" for w in sets for c in ("predicted", "real", "corr."))],
                             rows)]  # fmt: skip
    goals = []
    cv, sim = table.get("constant_velocity", {}), table.get("swift_sim", {})
    for where in sets:
        if where in cv and where in sim:
            ratio = _at(sim[where])[0] / _at(cv[where])[0]
            goals.append(f"- sim-trained SWIFT / constant velocity at 5 s on {where}: {ratio:.3f} "
                         f"({len(seeds['swift_sim'])} seed(s); goal <= 1)")  # fmt: skip
    tuned, real = table.get("swift_finetuned", {}).get(sets[0]), table.get("swift_real", {}).get(sets[0])
    if tuned and real:
        for horizon in (3.0, 4.0, 5.0):
            a, b = _at(tuned, horizon)[0], _at(real, horizon)[0]
            goals.append(f"- fine-tuned SWIFT against real-only SWIFT at {horizon:g} s on {sets[0]}: {a:.2f} vs "
                         f"{b:.2f} m ({'below' if a < b else 'not below'})")  # fmt: skip
    if goals:
        parts.append("\n".join(goals))
    return parts, {"table": table, "seeds": seeds, "goals": goals}
