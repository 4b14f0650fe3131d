"""Running an experiment of :data:`~.tables.EXPERIMENTS`: train every cell's run (resumable, shared between
cells and experiments that train the same configuration), evaluate it as the cell says, write the table.

Layout under ``out``: ``runs/<model>-<key>/`` one training run per distinct configuration (the key hashes the
whole configuration, so a changed cap or override is a new run), with its evaluations in ``eval/<name>.json``;
``data/<location>/`` the datasets; ``<experiment>.json`` / ``.md`` the table with the published one beside it.
"""

from __future__ import annotations

import hashlib
import json
import time
from dataclasses import asdict
from pathlib import Path

from ..config import apply_overrides, dataset_from_config, load_config, protocol, transfer_dataset
from ..config.named import MODELS_DIR
from ..config.settings import run_settings
from ..data.transforms import NOISE_UNIT_M, with_noisy_history
from ..models.registry import build_model
from ..report_io import markdown_table, write_report
from ..runs import CAPS, QUICK_SIM, QUICK_SWIFT, caps
from ..runs.ledger import fit_run, is_finished, run_model
from ..train import evaluate
from .tables import DEFAULT_LOCATIONS, EXPERIMENTS, Cell, Experiment


class Plan:
    """What an experiment trains and evaluates, given the dataset configuration and the settings of a sitting.

    Args:
        files: the dataset's configuration file(s) (names or paths, e.g. ``"sim"``).
        overrides: overrides of every run (the dataset's size, a seed, ...).
        out: the experiments' folder.
        locations: name -> the configurations (names or files) and ``key=value`` overrides of each location, other data
            a table trains or evaluates on (files layer over ``files``, before a cell's model file; overrides
            after the sitting's). A location with files is a dataset of its own: the sitting's ``data.*``
            overrides, which describe the plan's data, do not reach it (its own overrides do). Default
            :data:`DEFAULT_LOCATIONS`.
        models_dir: the folder of the model files cells name (default: the shipped ones, ``swift_pyg/configs/models``).
        max_minutes, max_epochs, patience: the caps of every run (:func:`swift_pyg.runs.caps`).
        quick: a few minutes of everything: a small SWIFT, two epochs of one minute, less simulated data.
        noise_unit: metres per unit of the noise level rho (:class:`~swift_pyg.data.NoisyHistory`); another than
            the default names its evaluations and tables apart (``-unit<u>``), next to the default's.
        evaluate_on: names of ``locations`` on whose every window the ``accuracy`` table evaluates each run too.
    """

    def __init__(
        self,
        files,
        overrides=(),
        out: str | Path = "runs/experiments",
        locations: dict | None = None,
        models_dir: str | Path | None = None,
        max_minutes: float = CAPS["max_minutes"],
        max_epochs: int = CAPS["max_epochs"],
        patience: int = CAPS["patience"],
        quick: bool = False,
        noise_unit: float = NOISE_UNIT_M,
        evaluate_on: tuple = (),
    ):
        self.files = [files] if isinstance(files, (str, Path)) else list(files)
        self.overrides, self.out, self.quick = list(overrides), Path(out), quick
        self.locations = {k: list(v) for k, v in (DEFAULT_LOCATIONS if locations is None else locations).items()}
        self.models_dir = MODELS_DIR if models_dir is None else Path(models_dir)
        self.limits = caps(max_minutes, max_epochs, patience, quick)
        self.noise_unit = noise_unit
        unknown = sorted(set(evaluate_on) - set(self.locations))
        if unknown:
            raise ValueError(f"evaluate_on {unknown}: not among the locations {sorted(self.locations)}")
        self.evaluate_on = tuple(evaluate_on)

    @property
    def unit_suffix(self) -> str:
        """``""`` at the default noise unit, else ``-unit<u>``: the names of its evaluations and tables."""
        return "" if self.noise_unit == NOISE_UNIT_M else f"-unit{self.noise_unit:g}"

    def location(self, name: str | None) -> tuple[list[str], list[str]]:
        """The configuration files and the overrides of location ``name`` (none for ``None``, the plan's data)."""
        if name is None:
            return [], []
        if name not in self.locations:
            raise ValueError(f"unknown location {name!r}; given: {sorted(self.locations)}")
        entries = self.locations[name]
        return [e for e in entries if "=" not in e], [e for e in entries if "=" in e]

    def config(self, cell: Cell) -> dict:
        """The training configuration of ``cell``."""
        for location in (cell.test_location, cell.cut_as):
            self.location(location)
        location_files, location_overrides = self.location(cell.location)
        files = [*self.files, *location_files]
        if cell.model is not None:
            path = self.models_dir / f"{cell.model}.yaml"
            if not path.is_file():
                raise FileNotFoundError(f"model file {path} not found (--models-dir: the folder of the model files)")
            files.append(path)
        config = load_config(files)
        quick = []  # first, so that the sitting's overrides win over them
        if self.quick:
            quick += QUICK_SIM if config["data"]["source"] in ("sim", "sumo") else ()
            quick += QUICK_SWIFT if config["model"]["name"] == "swift" else ()
        start = []
        if cell.init_from is not None:  # the best checkpoint by name, which training always writes (early stopping
            # watches val_loss): a finished run whose checkpoints were not kept (a clone) stays the same run
            start = [f"model.init_from={self.run_folder(self.config(cell.init_from)) / 'checkpoints' / 'best.ckpt'}"]
        root = self.out / "data" / (cell.location or "base")
        sitting = [o for o in self.overrides if not (location_files and o.startswith("data."))]
        overrides = [*quick, *sitting, *location_overrides, *cell.train, *start, *self.limits, f"data.root={root}"]
        return apply_overrides(config, overrides)

    def run_folder(self, config: dict) -> Path:
        """One folder per distinct configuration (:func:`~swift_pyg.config.settings.run_settings`: a spelled-out
        default names the same run, a rewritten regime table file another). What is not the run
        (:data:`~swift_pyg.config.settings.NOT_THE_RUN`) is not part of it: the caps, so that a run stopped at a cap
        that a later sitting raises trains on (:func:`~swift_pyg.runs.ledger.fit_run`), and ``data.root``, so that
        the folder's name does not depend on where ``--out`` lies or how it is spelled."""
        key = json.dumps(run_settings(config), sort_keys=True, default=str)
        return self.out / "runs" / f"{config['model']['name']}-{hashlib.sha1(key.encode()).hexdigest()[:10]}"


def evaluation_name(cell: Cell, plan: Plan) -> str:
    """The file name (in the run's ``eval/``) of the cell's evaluation: what was evaluated, cut how, with what
    noise, with departures or not."""
    where = "test" if cell.test_location is None else f"{cell.test_split}-{cell.test_location}"
    where += f"-as-{cell.cut_as}" if cell.cut_as is not None else ""
    where += f"-rho{cell.noise:g}{plan.unit_suffix}" if cell.noise else ""
    return where + ("-departure" if cell.departure else "")


def evaluation_set(plan: Plan, cell: Cell, config: dict):
    """The windows ``cell`` is scored on: the test split of its training data, or ``cell.test_split`` of
    ``cell.test_location``, cut as ``cell.cut_as`` (a location) or as the training data is."""
    if cell.test_location is None:
        return dataset_from_config(config, "test", log=False)
    cut = config if cell.cut_as is None else plan.config(Cell((), location=cell.cut_as))
    return transfer_dataset(cut, plan.config(Cell((), location=cell.test_location)), cell.test_split)


def run_cell(plan: Plan, cell: Cell, log=print) -> dict:
    """Train (or resume, or reuse) ``cell``'s run and evaluate it as the cell says; the cell's result."""
    config = plan.config(cell)
    run = plan.run_folder(config)
    if cell.init_from is not None:  # the run it starts from first
        first = plan.config(cell.init_from)
        fit_run(first, plan.run_folder(first), f"{' / '.join(cell.row)}: pretraining", log)
    summary, curve = fit_run(config, run, f"{' / '.join(cell.row)}", log)
    path = run / "eval" / f"{evaluation_name(cell, plan)}.json"
    if path.is_file():
        metrics = json.loads(path.read_text())
    else:
        start = time.perf_counter()
        dataset = with_noisy_history(evaluation_set(plan, cell, config), cell.noise, plan.noise_unit)
        p = protocol(config)
        reference = build_model("constant_velocity", {}, p) if cell.departure else None
        metrics = evaluate(run_model(config, run), dataset, p, reference=reference)
        metrics["evaluation_seconds"] = time.perf_counter() - start
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(json.dumps(metrics, indent=2))
    return {
        "row": list(cell.row),
        "run": str(run),
        "epochs": summary["epochs"],
        "minutes": summary["minutes"],
        "curve": curve,
        "metrics": metrics,
    }


def metric_columns(metrics: dict) -> list[tuple[str, object]]:
    """``(column, value)`` of a cell's overall metrics: RMSE at each horizon, then minADE / minFDE (each k)."""
    out = [(f"{h:g} s", v) for h, v in zip(metrics["horizons_s"], metrics["rmse"])]
    return out + [(k, v) for k, v in metrics.items() if k.startswith(("min_ade", "min_fde"))]


def relative_changes(experiment: Experiment, results: list[dict]) -> list[list]:
    """Each row's change (%) in every metric against the row that differs only in the reference column."""
    if experiment.relative_to is None:
        return []
    column, reference = experiment.relative_to
    at = experiment.columns.index(column)
    base = {tuple(r["row"][:at] + r["row"][at + 1 :]): r for r in results if r["row"][at] == reference}
    rows = []
    for r in results:
        ref = base.get(tuple(r["row"][:at] + r["row"][at + 1 :]))
        if r["row"][at] != reference and ref is not None:
            pairs = zip(metric_columns(r["metrics"]), metric_columns(ref["metrics"]))
            rows.append(r["row"] + [f"{100 * (v / w - 1):+.1f} %" for (_, v), (_, w) in pairs])
    return rows


def results_table(columns, results: list[dict]) -> str:
    """The Markdown table of cells' results: the key columns, epochs, minutes and the overall metrics."""
    names = [name for name, _ in metric_columns(results[0]["metrics"])]
    rows = [
        r["row"] + [r["epochs"], f"{r['minutes']:.1f}"] + [v for _, v in metric_columns(r["metrics"])] for r in results
    ]
    return markdown_table([*columns, "epochs", "minutes", *names], rows)


def equal_epochs_table(columns, results: list[dict]) -> str | None:
    """Under a wall-clock cap a cheaper cell trains more epochs: the validation RMSE at 5 s of every trained
    run after the epochs that all of them reached, with the minutes each took to get there (one row per run: the
    first cell that reads it). ``None`` where fewer than two runs trained or all stopped at the same epoch."""
    runs = {}
    for r in results:
        if r["curve"]:
            runs.setdefault(r["run"], r)
    trained = list(runs.values())
    if len(trained) < 2 or len({r["curve"][-1]["epoch"] for r in trained}) == 1:
        return None
    epochs = min(r["curve"][-1]["epoch"] for r in trained)
    at = [max((c for c in r["curve"] if c["epoch"] <= epochs), key=lambda c: c["epoch"]) for r in trained]
    rows = [r["row"] + [f"{c['minutes']:.1f}", c["val_rmse_5s"]] for r, c in zip(trained, at)]
    heading = (f"Validation RMSE at 5 s after {epochs} epochs, the most that every trained run reached (the table "
               "above is each cell's test split at its own last epoch).")  # fmt: skip
    return heading + "\n\n" + markdown_table([*columns, f"minutes to epoch {epochs}", "val 5 s"], rows)


def published_tables(experiment: Experiment) -> list[str]:
    """The experiment's published tables as Markdown, each with its label and dataset."""
    parts = []
    for table in experiment.published:
        parts += [
            f"Published ({table.label}, the paper's {table.dataset}, its baselines; not measured here).",
            markdown_table(list(table.columns), [list(row) for row in table.rows]),
        ]
    return parts


def markdown(experiment: Experiment, results: list[dict], description: str, limits: list[str], summary=()) -> str:
    """The table's Markdown: the data and caps, every cell's result, the experiment's ``summary`` parts, the
    relative changes, the equal-epochs comparison and the published tables."""
    parts = [
        f"Data: {description}. Each cell trained under `{' '.join(limits)}`. RMSE (m) of the most probable mode at "
        "each horizon, minADE / minFDE (m) over the modes.",
        results_table(experiment.columns, results),
        *summary,
    ]
    changes = relative_changes(experiment, results)
    if changes:
        column, reference = experiment.relative_to
        names = [name for name, _ in metric_columns(results[0]["metrics"])]
        parts += [f"Change against {column} = {reference}.", markdown_table([*experiment.columns, *names], changes)]
    equal = equal_epochs_table(experiment.columns, results)
    return "\n\n".join(parts + ([equal] if equal else []) + published_tables(experiment))


def select_cells(name: str, plan: Plan, cells: list[int] | None = None) -> list[tuple[int, Cell]]:
    """The cells of experiment ``name`` with their indices: all, or those at the indices ``cells``."""
    if name not in EXPERIMENTS:
        raise ValueError(f"unknown experiment {name!r}; one of {sorted(EXPERIMENTS)}")
    every = list(enumerate(EXPERIMENTS[name].cells(plan)))
    if cells is None:
        return every
    bad = [i for i in cells if not 0 <= i < len(every)]
    if bad:
        raise ValueError(f"{name} has cells 0..{len(every) - 1}, not {bad}")
    return [every[i] for i in cells]


def describe(name: str, plan: Plan, cells: list[int] | None = None) -> list[str]:
    """One line per cell: its index, row, run folder and whether the run is still to train."""
    lines = []
    for i, cell in select_cells(name, plan, cells):
        try:
            config = plan.config(cell)
        except (ValueError, FileNotFoundError) as error:  # flowadapt's grid table, before the grid
            lines.append(f"{i}: {' / '.join(cell.row)}: not yet configured ({error})")
            continue
        run = plan.run_folder(config)
        lines.append(f"{i}: {' / '.join(cell.row)}: {run} ({'trained' if is_finished(config, run) else 'to train'})")
    return lines


def run_experiment(name: str, plan: Plan, cells: list[int] | None = None, log=print) -> dict:
    """Run the experiment ``name`` (all its cells, or those at the indices ``cells``) and write
    ``<out>/<report>.json`` and ``.md`` (``report``: the name, with :attr:`Plan.unit_suffix` where cells are
    noisy); returns the JSON's content. (``flowadapt`` runs its grid first: :func:`swift_pyg.experiments.run`.)"""
    chosen = [cell for _, cell in select_cells(name, plan, cells)]
    experiment = EXPERIMENTS[name]
    results = [run_cell(plan, cell, log) for cell in chosen]
    description = ", ".join(map(str, plan.files)) + (" " + " ".join(plan.overrides) if plan.overrides else "")
    used = dict.fromkeys(
        name
        for cell in chosen
        for name in (cell.location, cell.test_location, cell.cut_as, cell.init_from and cell.init_from.location)
        if name
    )
    if used:
        description += "; locations: " + "; ".join(f"{name} = {' '.join(plan.locations[name])}" for name in used)
    noisy = any(cell.noise for cell in chosen)
    if noisy:
        description += f"; noise rho in units of {plan.noise_unit:g} m (standard deviation per coordinate)"
    summary, extra = experiment.summary(results, plan) if experiment.summary else ([], {})
    text = markdown(experiment, results, description, plan.limits, summary)
    result = {
        "experiment": name,
        "report": name + (plan.unit_suffix if noisy else ""),
        "labels": experiment.labels,
        "title": experiment.title,
        "columns": list(experiment.columns),
        "data": {
            "files": list(map(str, plan.files)),
            "overrides": plan.overrides,
            "locations": plan.locations,
            "evaluate_on": list(plan.evaluate_on),
        },
        "caps": plan.limits,
        **({"noise_unit_m": plan.noise_unit} if noisy else {}),
        "quick": plan.quick,
        "cells": results,
        "published": [asdict(p) for p in experiment.published],
        **({"summary": extra} if extra else {}),
    }
    write_report(plan.out, result["report"], result, text, experiment.title)
    return result
