"""The alpha / beta / gamma grid per flow regime (``tab:flowadapt`` and its figure), and one round of using it.

For a trained SWIFT with a learned graph, every scene of a regime whose Flow Regime Encoder confidence in
the scene's labelled regime reaches ``threshold`` (0.6 as the paper) is predicted again with alpha, beta,
gamma fixed (:class:`FixedGraphParams`: the model's ``forward(data, graph_params)``) at every point of a grid
over [0.1, 0.9]. The error at each point (RMSE at the protocol's last horizon, or its first minADE where it
reports no RMSE) gives, per regime:

* the normalised error heat map over (alpha, beta) at the best gamma, ``(e - min) / (max - min)`` (PNG);
* the optimal range of each parameter: the grid values whose error, minimised over the other two, lies
  within ``tolerance`` (relative) of the regime's best;
* the best (alpha, beta) as a per-regime table in the format the small-world spec reads
  (:func:`~swift_pyg.smallworld.write_regime_table`, ``graph.regime_table=FILE``).

That table changes E_op, the learned graph's training target, so judging it needs a retraining: the
``flowadapt`` experiment trains SWIFT again with it and evaluates both on the test split.
"""

from __future__ import annotations

import itertools
import json
from dataclasses import asdict
from pathlib import Path

import numpy as np
import torch
from torch_geometric.loader import DataLoader
from tqdm.auto import tqdm

from ..config import dataset_from_config, graph_spec, protocol
from ..data import FOLLOW_BATCH
from ..flow.statistics import REGIMES
from ..protocol import resolve_protocol
from ..report_io import markdown_table, write_report
from ..runs.ledger import fit_run, run_model
from ..smallworld import write_regime_table
from ..train import evaluate
from ..viz.backend import subplots
from .runner import Plan, published_tables, results_table, run_cell, select_cells
from .tables import EXPERIMENTS, flowadapt_table


def grid_values(step: float = 0.2, low: float = 0.1, high: float = 0.9) -> list[float]:
    """The grid of one parameter: ``low, low + step, ...`` up to ``high`` (rounded to 6 decimals)."""
    if not 0 < step <= high - low:
        raise ValueError(f"grid step must be in (0, {high - low:g}], got {step}")
    n = int(np.floor((high - low) / step + 1e-9)) + 1
    return [round(low + i * step, 6) for i in range(n)]


@torch.inference_mode()
def confident_scenes(model, dataset, threshold: float = 0.6, max_per_regime: int | None = None, batch_size=128):
    """The scenes of ``dataset`` whose labelled ``regime`` has the model's regime probability at least
    ``threshold``, at most ``max_per_regime`` of each regime (the first in the dataset's order); returns the
    scenes and the count per regime."""
    if getattr(model, "regime_encoder", None) is None or getattr(model, "learner", None) is None:
        raise ValueError("the alpha/beta/gamma grid needs a SWIFT with the Flow Regime Encoder and a learned graph")
    model.eval()
    device = next(model.parameters()).device
    chosen, counts, index = [], dict.fromkeys(REGIMES, 0), 0
    for batch in DataLoader(dataset, batch_size=batch_size, follow_batch=FOLLOW_BATCH):
        if "regime" not in batch:
            raise ValueError("the alpha/beta/gamma grid needs scenes with regime labels (FlowRegimeLabel)")
        batch = batch.to(device)
        prob = model(batch).regime_logits.softmax(-1)
        regime = batch.regime.view(-1)
        confidence = prob.gather(1, regime[:, None]).squeeze(1)
        for r, c in zip(regime.tolist(), confidence.tolist()):
            name = REGIMES[r]
            if c >= threshold and (max_per_regime is None or counts[name] < max_per_regime):
                chosen.append(dataset[index])
                counts[name] += 1
            index += 1
    return chosen, counts


class FixedGraphParams(torch.nn.Module):
    """``model`` with (alpha, beta, gamma) fixed to ``params [3]`` for every scene (SWIFT's ``graph_params``)."""

    def __init__(self, model: torch.nn.Module, params: torch.Tensor):
        super().__init__()
        self.model = model
        self.register_buffer("params", params)

    def forward(self, data, agents: torch.Tensor | None = None):
        return self.model(data, graph_params=self.params, agents=agents)


def _error(metrics: dict) -> float:
    if metrics["rmse"]:
        return metrics["rmse"][-1]
    return next(v for k, v in metrics.items() if k.startswith("min_ade"))


def grid_errors(model, scenes: list, values: list[float], protocol="highway", progress: bool = True) -> dict:
    """Error per regime at every (alpha, beta, gamma) of ``values`` cubed: regime -> array ``[A, B, G]``."""
    protocol = resolve_protocol(protocol)
    errors = {r: np.full((len(values),) * 3, np.nan) for r in REGIMES}
    points = list(itertools.product(range(len(values)), repeat=3))
    for a, b, g in tqdm(points, desc="alpha/beta/gamma grid", disable=not progress):
        fixed = FixedGraphParams(model, torch.tensor([values[a], values[b], values[g]]))
        metrics = evaluate(fixed, scenes, protocol)
        for regime, m in metrics.get("per_regime", {}).items():
            errors[regime][a, b, g] = _error(m)
    return {r: e for r, e in errors.items() if not np.isnan(e).all()}


def optimal_ranges(errors: dict, values: list[float], tolerance: float = 0.01) -> dict:
    """Per regime: the best (alpha, beta, gamma), its error, and each parameter's optimal range (the grid values
    whose error, minimised over the other two parameters, is within ``tolerance`` of the best)."""
    out = {}
    for regime, e in errors.items():
        best = float(np.nanmin(e))
        at = np.unravel_index(np.nanargmin(e), e.shape)
        ranges = {}
        for axis, name in enumerate(("alpha", "beta", "gamma")):
            profile = np.nanmin(np.moveaxis(e, axis, 0).reshape(len(values), -1), axis=1)
            near = [values[i] for i in np.flatnonzero(profile <= best * (1 + tolerance))]
            ranges[name] = [min(near), max(near)]
        out[regime] = {
            "best": dict(zip(("alpha", "beta", "gamma"), (values[i] for i in at))),
            "error": best,
            "ranges": ranges,
        }
    return out


def plot_heat_maps(errors: dict, values: list[float], path: str | Path, title: str = "") -> None:
    """Normalised error over (alpha, beta) at each regime's best gamma, one panel per regime."""
    fig, axes = subplots(1, len(errors), figsize=(4.2 * len(errors), 3.8), squeeze=False)
    for ax, (regime, e) in zip(axes[0], errors.items()):
        g = np.unravel_index(np.nanargmin(e), e.shape)[2]
        plane = e[:, :, g]
        norm = (plane - np.nanmin(e)) / max(np.nanmax(e) - np.nanmin(e), 1e-12)
        image = ax.imshow(norm.T, origin="lower", cmap="viridis", vmin=0, vmax=1, aspect="auto")
        ticks = range(len(values))
        ax.set_xticks(ticks, [f"{v:g}" for v in values])
        ax.set_yticks(ticks, [f"{v:g}" for v in values])
        ax.set(xlabel="alpha", ylabel="beta", title=f"{regime} (gamma {values[g]:g})")
        fig.colorbar(image, ax=ax, label="normalised error")
    if title:
        fig.suptitle(title)
    fig.tight_layout()
    fig.savefig(path, dpi=120)


def regime_grid(
    model,
    dataset,
    out: str | Path,
    protocol="highway",
    step: float = 0.2,
    threshold: float = 0.6,
    max_per_regime: int | None = 300,
    tolerance: float = 0.01,
    progress: bool = True,
    record: dict | None = None,
) -> dict:
    """The whole grid study of one model on one dataset, written to ``out``: ``regime_grid.json`` (errors,
    ranges, scene counts), ``regime_grid.png`` (heat maps) and ``regime_table.json`` (the best (alpha, beta)
    per regime; a regime without confident scenes keeps the neutral 0.5, 0.5 and is named in ``source``).
    ``record``: more fields for ``regime_grid.json`` (what the grid ran on)."""
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    values = grid_values(step)
    scenes, counts = confident_scenes(model, dataset, threshold, max_per_regime)
    if not scenes:
        raise ValueError(f"no scene reaches regime confidence {threshold}: nothing to grid")
    errors = grid_errors(model, scenes, values, protocol, progress)
    if not errors:
        raise ValueError("the alpha/beta/gamma grid found no regime-labelled windows among the chosen scenes")
    ranges = optimal_ranges(errors, values, tolerance)
    plot_heat_maps(errors, values, out / "regime_grid.png", f"step {step:g}, confidence >= {threshold:g}")
    table = [(ranges[r]["best"]["alpha"], ranges[r]["best"]["beta"]) if r in ranges else (0.5, 0.5) for r in REGIMES]
    missing = [r for r in REGIMES if r not in ranges]
    source = (
        f"swift_pyg.experiments.flowadapt grid: step {step:g}, regime confidence >= {threshold:g}, "
        f"scenes {counts}" + (f"; no confident scenes of {missing}: neutral (0.5, 0.5)" if missing else "")
    )
    write_regime_table(out / "regime_table.json", table, source)
    result = {
        "values": values,
        "threshold": threshold,
        "max_per_regime": max_per_regime,
        "tolerance": tolerance,
        "scenes": counts,
        "ranges": ranges,
        "errors": {r: e.tolist() for r, e in errors.items()},
        **(record or {}),
    }
    (out / "regime_grid.json").write_text(json.dumps(result, indent=2))
    return result


def run_flowadapt(
    plan: Plan,
    cells: list[int] | None = None,
    step: float = 0.2,
    threshold: float = 0.6,
    max_per_regime: int | None = 300,
    tolerance: float = 0.01,
    log=print,
) -> dict:
    """One round of ``tab:flowadapt``: train SWIFT with today's E_op table (or reuse the run), grid alpha, beta,
    gamma per regime on the **validation** split (choosing on the test split would leak), write the table,
    train SWIFT again with E_op built from it and, for comparison, with the paper's table, and evaluate all
    three on the test split (or only the cells at the indices ``cells``; the grid runs on the first cell's model
    whichever are chosen); writes ``<out>/flowadapt.json`` / ``.md`` and the grid's files under
    ``<out>/flowadapt/``."""
    experiment = EXPERIMENTS["flowadapt"]
    config = plan.config(experiment.cells(plan)[0])
    if not graph_spec(config).per_regime:
        raise ValueError("flowadapt compares per-regime E_op tables: it needs graph.per_regime=true")
    run = plan.run_folder(config)
    fit_run(config, run, "flowadapt: SWIFT", log)
    folder = flowadapt_table(plan).parent
    settings = {"values": grid_values(step), "threshold": threshold, "max_per_regime": max_per_regime,
                "tolerance": tolerance, "run": run.name}  # fmt: skip
    done = folder / "regime_grid.json"
    grid = json.loads(done.read_text()) if done.is_file() else {}
    if {k: grid.get(k) for k in settings} != settings or not flowadapt_table(plan).is_file():
        log(f"flowadapt: the alpha/beta/gamma grid ({len(settings['values']) ** 3} points) in {folder}")
        val = dataset_from_config(config, "val", log=False)
        model = run_model(config, run)
        grid = regime_grid(model, val, folder, protocol(config), step, threshold, max_per_regime, tolerance,
                           record={"run": settings["run"]})  # fmt: skip
    results = [run_cell(plan, cell, log) for _, cell in select_cells("flowadapt", plan, cells)]
    fmt = lambda r: f"[{r[0]:g}-{r[1]:g}]"  # noqa: E731
    range_rows = [
        [regime, *(fmt(grid["ranges"][regime]["ranges"][p]) for p in ("alpha", "beta", "gamma")),
         f"{grid['ranges'][regime]['error']:.2f}", f"{np.nanmax(np.array(grid['errors'][regime], float)):.2f}",
         grid["scenes"][regime]]
        for regime in REGIMES if regime in grid["ranges"]
    ]  # fmt: skip
    text = "\n\n".join(
        [
            f"Optimal ranges on the validation split (grid step {step:g}; scenes with regime confidence >= "
            f"{threshold:g}; a value is in the range when the error, minimised over the other two, is within "
            f"{100 * tolerance:g} % of the best; the worst error over the grid says how much the three matter).",
            markdown_table(
                ["regime", "alpha", "beta", "gamma", "best error (m)", "worst error (m)", "scenes"], range_rows
            ),
            "E_op built from each per-regime table, SWIFT trained on it, test split.",
            results_table(experiment.columns, results),
            *published_tables(experiment),
        ]
    )
    result = {
        "experiment": "flowadapt",
        "labels": experiment.labels,
        "grid": {k: v for k, v in grid.items() if k != "errors"},
        "regime_table": str(flowadapt_table(plan)),
        "caps": plan.limits,
        "quick": plan.quick,
        "cells": results,
        "published": [asdict(p) for p in experiment.published],
    }
    write_report(plan.out, "flowadapt", result, text, "The alpha / beta / gamma grid per regime, one round")
    return result
