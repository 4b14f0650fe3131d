"""Every table as cells of one harness: the paper's experiments, with the paper's published numbers beside them,
and the package's own accuracy and sim-to-real tables.

Each :class:`Experiment` lists its cells: what one row trains (a shipped model configuration, configuration
overrides, a location, a run to start from) and how it is evaluated (noise on the histories, another location or
split). Cells that train the same configuration share one run, across experiments too. The published numbers are
the SWIFT paper's (its Experiments section), on the paper's datasets and against the paper's baselines; the measured
tables use the data and the protocol a user runs them on, and the package's baselines (LSTM, constant
velocity) where the paper's (BAT, GaVa, HLTP, STDAN) are not implemented here.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import NamedTuple

from .summaries import accuracy_summary, sim_to_real_summary

#: The noise levels of ``tab:robustness`` (rho, in units of :class:`~swift_pyg.data.NoisyHistory`'s ``unit``).
NOISE_LEVELS = (0.0, 3.0, 6.0)

#: The reduced training fraction of ``tab:sample_efficiency`` and ``tab:struct_setting_summary``.
REDUCED_FRACTION = 0.6
_REDUCED_PERCENT = round(100 * REDUCED_FRACTION)

#: The locations of ``cross_location`` on the simulator, when none are given: two road layouts.
DEFAULT_LOCATIONS = {"on_ramp": ("data.options.layout=on_ramp",), "lane_drop": ("data.options.layout=lane_drop",)}

#: The switches of the ablation columns: the overrides that remove each part of SWIFT.
WITHOUT = {
    "IR": "model.config.ablations.pairwise=true",  # interaction reasoning -> the direct channel only
    "SE": "model.config.ablations.static_encoder=false",
    "DE": "model.config.ablations.dynamic_encoder=false",
    "HD": "model.config.ablations.hybrid_decoder=false",
    "FRE": "model.config.ablations.flow_regime_encoder=false",
    "SWIN": "model.config.ablations.graph=radius",
}

RMSE_COLUMNS = ("1 s", "2 s", "3 s", "4 s", "5 s")
NUSCENES_COLUMNS = ("minADE_5", "minADE_1", "minFDE_1")


@dataclass(frozen=True)
class Cell:
    """One row of a table.

    Args:
        row: the row's values in the experiment's key columns.
        model: the name of a model configuration (``swift_pyg/configs/models/``; ``None``: the SWIFT of the
            dataset's configuration).
        train: configuration overrides of the training run.
        noise: rho of :class:`~swift_pyg.data.NoisyHistory` on the evaluated histories (0: clean).
        location: train on this location (a name of the plan's locations); ``None``: the data as given.
        test_location: evaluate on this location's ``test_split`` instead of the test split of the training data.
        test_split: the split of ``test_location`` (``all``: every window).
        cut_as: the location whose configuration cuts (protocol, window, regime OVM, graph spec) the evaluated
            windows; ``None``: the training configuration's.
        init_from: a cell whose run's best checkpoint starts this cell's training (fine-tuning); trained first.
        departure: also measure how far the predictions depart from constant velocity's, against how far the real
            futures do (``evaluate``'s ``departure``).
    """

    row: tuple
    model: str | None = None
    train: tuple = ()
    noise: float = 0.0
    location: str | None = None
    test_location: str | None = None
    test_split: str = "all"
    cut_as: str | None = None
    init_from: Cell | None = None
    departure: bool = False


@dataclass(frozen=True)
class Published:
    """A table as the paper prints it: its LaTeX label, the dataset, its columns and rows."""

    label: str
    dataset: str
    columns: tuple
    rows: tuple


@dataclass(frozen=True)
class Experiment:
    """A table: its key columns, its cells (a function of the :class:`~.runner.Plan`, whose ``locations`` and
    ``evaluate_on`` some tables read and whose ``out`` the grid's table lies in), the paper's published tables
    (none for the package's own), optionally a column whose ``reference`` value each row is compared with (the
    relative change of every metric, as the paper's "Drop (%)" rows), and optionally a ``summary`` of the cells'
    results: ``summary(results, plan) -> (Markdown parts, JSON fields)`` (:mod:`.summaries`)."""

    name: str
    title: str
    columns: tuple
    cells: Callable[[object], list[Cell]]
    published: tuple = ()
    relative_to: tuple | None = None
    summary: Callable | None = None

    @property
    def labels(self) -> list[str]:
        return [p.label for p in self.published]


def _switches(off: tuple) -> tuple:
    return tuple(WITHOUT[name] for name in off)


def _tick(on: bool) -> str:
    return "✓" if on else ""


def _robustness(plan) -> list[Cell]:
    models = (("SWIFT", None), ("LSTM", "lstm"), ("constant velocity", "constant_velocity"))
    return [Cell((f"{rho:g}", name), model, noise=rho) for rho in NOISE_LEVELS for name, model in models]


def _sample_efficiency(plan) -> list[Cell]:
    fraction = f"data.train_fraction={REDUCED_FRACTION}"
    percent = str(_REDUCED_PERCENT)
    return [
        cell
        for name, model in (("SWIFT", None), ("LSTM", "lstm"))
        for cell in (Cell((name, "100"), model), Cell((name, percent), model, (fraction,)))
    ]


def _cross_location(plan) -> list[Cell]:
    locations = plan.locations
    if len(locations) < 2:
        raise ValueError(f"cross_location needs at least two locations, got {sorted(locations)}")
    models = (("SWIFT", None), ("LSTM", "lstm"), ("constant velocity", "constant_velocity"))
    return [
        Cell((f"{a} -> {b}", name), model, location=a, test_location=b)
        for a in locations
        for b in locations
        if a != b
        for name, model in models
    ]


#: The rows of ``tab:interaction_ablation``: which of IR, SE, DE, HD are on.
COMPONENT_ROWS = (
    (True, False, True, True),
    (True, True, False, True),
    (True, False, False, True),
    (False, True, True, True),
    (True, True, True, True),
)


def _components(plan) -> list[Cell]:
    names = ("IR", "SE", "DE", "HD")
    return [
        Cell(tuple(map(_tick, on)), train=_switches(tuple(n for n, o in zip(names, on) if not o)))
        for on in COMPONENT_ROWS
    ]


def _fusion(plan) -> list[Cell]:
    return [
        Cell((name,), train=(f"model.config.architecture.decoder_fusion={value}",))
        for name, value in (("Add", "add"), ("Concatenation", "concat"), ("Attention", "attention"))
    ]


#: The rows of ``tab:struct_setting_summary``: FRE on, SWIN on, training percent, noise rho.
STRUCTURE_ROWS = (
    (False, False, _REDUCED_PERCENT, 0.0),
    (False, True, _REDUCED_PERCENT, 0.0),
    (True, True, _REDUCED_PERCENT, 0.0),
    (False, False, 100, 6.0),
    (False, False, 100, 3.0),
    (True, True, 100, 6.0),
    (True, True, 100, 0.0),
)


def _structure(plan) -> list[Cell]:
    cells = []
    for fre, swin, percent, rho in STRUCTURE_ROWS:
        off = tuple(name for name, on in (("FRE", fre), ("SWIN", swin)) if not on)
        fraction = () if percent == 100 else (f"data.train_fraction={percent / 100:g}",)
        cells.append(
            Cell((_tick(fre), _tick(swin), str(percent), f"{rho:g}"), train=_switches(off) + fraction, noise=rho)
        )
    return cells


#: The rows of ``tab:lossweights_abalation``: (lambda_a, lambda_b, lambda_c).
LOSS_WEIGHT_ROWS = ((1.0, 0.1, 0.1), (0.5, 0.5, 0.5), (1.0, 0.5, 0.5))


def _loss_weights(plan) -> list[Cell]:
    return [
        Cell(tuple(f"{w:g}" for w in weights), train=(f"protocol.loss_weights=[{','.join(map(str, weights))}]",))
        for weights in LOSS_WEIGHT_ROWS
    ]


def _connection_cost(plan) -> list[Cell]:
    return [Cell((str(varphi),), train=(f"graph.varphi={varphi}",)) for varphi in (1, 2, 3)]


def flowadapt_table(plan) -> Path:
    """Where ``flowadapt`` writes the per-regime table its grid chose."""
    return Path(plan.out) / "flowadapt" / "regime_table.json"


def _flowadapt(plan) -> list[Cell]:
    return [
        Cell(("default table",)),
        Cell(("grid table",), train=(f"graph.regime_table={flowadapt_table(plan)}",)),
        Cell(("paper's table",), train=("graph.regime_table=paper",)),
    ]


class AccuracyRow(NamedTuple):
    """A row of the accuracy table: its model file (``None``: the dataset file's SWIFT), further overrides (training
    choices measured as rows of their own) and its seeds."""

    model: str | None
    overrides: tuple = ()
    seeds: tuple = (0,)


#: The accuracy table's rows: fair baselines, SWIFT, its ablations and training choices, each against "swift".
ACCURACY_ROWS = {
    "constant_velocity": AccuracyRow("constant_velocity"),
    "lstm": AccuracyRow("lstm", seeds=(0, 1)),
    "mlp_history": AccuracyRow("mlp"),
    "mlp_neighbours": AccuracyRow("mlp_neighbours"),
    "swift": AccuracyRow(None, seeds=(0, 1, 2)),
    # the paper's ablations, two seeds each: their effects are stated against the seeds' spread; a third for the
    # one whose two seeds' range overlapped SWIFT's at the 60-minute cap
    "swift_without_swin": AccuracyRow("swift_without_swin", seeds=(0, 1, 2)),
    "swift_without_fre": AccuracyRow("swift_without_fre", seeds=(0, 1)),
    "swift_pairwise": AccuracyRow("swift_pairwise", seeds=(0, 1)),
    # one mode (K = 1: RMSE's mode is the only one), one scene per target (the same scored windows, each centred in
    # its own scene), and L_c on the learner's probabilities before the threshold
    "swift_one_mode": AccuracyRow(None, ("model.config.architecture.modes=1",), seeds=(0, 1)),
    "swift_per_target": AccuracyRow(None, ("data.window.scenes=per_target",)),
    "swift_l_c_on_probability": AccuracyRow(None, ("model.config.loss.interaction_loss_on=probability",), seeds=(0, 1)),
    # the paper's straight-through estimator: every candidate's message weighted 0 or 1, dropped ones trained too
    "swift_every_candidate": AccuracyRow(None, ("model.config.architecture.straight_through=every",), seeds=(0, 1)),
    # the paper's forms where the defaults depart from it, one at a time, then all together (the model file
    # swift_paper), and the paper's self-loops taken out: each against "swift", worse, equal or better
    "swift_all_pairs": AccuracyRow(None, ("model.config.architecture.candidates=null",), seeds=(0, 1)),
    "swift_paper_regime_table": AccuracyRow(None, ("graph.regime_table=paper",), seeds=(0, 1)),
    "swift_paper": AccuracyRow("swift_paper", seeds=(0, 1)),
    "swift_without_self_loops": AccuracyRow(None, ("model.config.ablations.self_loops=false",), seeds=(0, 1)),
}
#: The data seed of every accuracy run unless the sitting gives ``data.seed``: one dataset (simulation, split) for
#: every cell; a run's seed sets its training only.
ACCURACY_DATA_SEED = 0


def _accuracy_data_seed(plan) -> str:
    """The sitting's last ``data.seed=...`` override (another split, or simulation, for every cell), else
    :data:`ACCURACY_DATA_SEED`."""
    given = [o.split("=", 1)[1] for o in plan.overrides if o.startswith("data.seed=")]
    return given[-1] if given else str(ACCURACY_DATA_SEED)


def _accuracy(plan) -> list[Cell]:
    cells = []
    data_seed = _accuracy_data_seed(plan)
    for name, row in ACCURACY_ROWS.items():
        for seed in row.seeds:
            train = (*row.overrides, f"seed={seed}", f"data.seed={data_seed}")
            cells.append(Cell((name, str(seed), "test"), row.model, train))
            cells += [
                Cell((name, str(seed), where), row.model, train, test_location=where) for where in plan.evaluate_on
            ]
    return cells


#: The locations the sim-to-real table needs: the real training data and the real scenes it is scored on.
SIM_TO_REAL_LOCATIONS = ("us101", "commonroad")
#: The location of the sim-to-real table's simulated training data, where given (else the plan's data).
SIM_LOCATION = "sim"
#: The learning rate of the fine-tuning rows (pretrained on the simulator, then trained on the real data).
FINETUNE_LR = 3e-4
#: The real windows every sim-to-real row is scored on, cut as the real training data is: (name, location, split).
SIM_TO_REAL_SETS = (("us101_test", "us101", "test"), ("commonroad", "commonroad", "all"))
#: The training seeds of every trained sim-to-real row; a fine-tuned row starts from the simulator run of its seed.
SIM_TO_REAL_SEEDS = (0, 1)


def _sim_to_real(plan) -> list[Cell]:
    missing = [name for name in SIM_TO_REAL_LOCATIONS if name not in plan.locations]
    if missing:
        raise ValueError(f"sim_to_real needs the locations {list(SIM_TO_REAL_LOCATIONS)} (--location NAME=...), "
                         f"missing {missing}")  # fmt: skip
    real = SIM_TO_REAL_LOCATIONS[0]
    simulated = SIM_LOCATION if SIM_LOCATION in plan.locations else None  # else the plan's own data
    trained = {("constant_velocity", "-"): Cell((), "constant_velocity", location=real)}
    for seed in SIM_TO_REAL_SEEDS:  # seed by seed: a seed's rows are consecutive cells
        for name, model in (("lstm", "lstm"), ("swift", None)):
            sim = Cell((), model, (f"seed={seed}",), location=simulated)
            trained.update({
                (f"{name}_sim", str(seed)): sim,
                (f"{name}_real", str(seed)): Cell((), model, (f"seed={seed}",), location=real),
                (f"{name}_finetuned", str(seed)): Cell((), model, (f"optim.lr={FINETUNE_LR}", f"seed={seed}"),
                                                       location=real, init_from=sim),
            })  # fmt: skip
    return [
        Cell((*row, where), c.model, c.train, location=c.location, test_location=location, test_split=split,
             cut_as=real, init_from=c.init_from, departure=True)
        for row, c in trained.items()
        for where, location, split in SIM_TO_REAL_SETS
    ]  # fmt: skip


EXPERIMENTS: dict[str, Experiment] = {
    e.name: e
    for e in (
        Experiment(
            "robustness",
            "Noise on the observed histories at evaluation (models trained on clean data)",
            ("noise rho", "model"),
            _robustness,
            (
                Published(
                    "tab:robustness",
                    "NGSIM",
                    ("noise rho", "model", *RMSE_COLUMNS),
                    (
                        ("0", "BAT", 0.23, 0.81, 1.54, 2.52, 3.62),
                        ("0", "GaVa", 0.40, 0.94, 1.52, 2.24, 3.13),
                        ("0", "SWIFT", 0.34, 0.80, 1.23, 1.98, 2.75),
                        ("3", "BAT", 0.28, 0.90, 1.65, 2.68, 3.82),
                        ("3", "GaVa", 0.45, 1.05, 1.64, 2.43, 3.39),
                        ("3", "SWIFT", 0.37, 0.87, 1.32, 2.05, 2.83),
                        ("6", "BAT", 0.45, 1.15, 2.18, 3.32, 4.34),
                        ("6", "GaVa", 0.53, 1.28, 2.00, 3.10, 4.05),
                        ("6", "SWIFT", 0.42, 0.97, 1.48, 2.26, 3.12),
                    ),
                ),
            ),
            relative_to=("noise rho", "0"),
        ),
        Experiment(
            "sample_efficiency",
            f"Training on a seeded {100 * REDUCED_FRACTION:g} % of the training vehicles (nested subsets)",
            ("model", "train %"),
            _sample_efficiency,
            (
                Published(
                    "tab:sample_efficiency",
                    "MoCAD",
                    ("model", "train %", *RMSE_COLUMNS),
                    (
                        ("SWIFT", "100", 0.33, 0.65, 1.19, 1.87, 2.36),
                        ("SWIFT", "60", 0.41, 0.77, 1.33, 2.13, 2.63),
                        ("HLTP", "100", 0.55, 0.76, 1.44, 2.39, 3.27),
                        ("HLTP", "60", 0.72, 1.04, 1.75, 2.89, 4.09),
                    ),
                ),
            ),
            relative_to=("train %", "100"),
        ),
        Experiment(
            "cross_location",
            "Train on one location, evaluate on every window of another",
            ("transfer", "model"),
            _cross_location,
            (
                Published(
                    "tab:crossdatasetI80",
                    "NGSIM",
                    ("transfer", "model", *RMSE_COLUMNS),
                    (
                        ("I-80 -> US-101", "STDAN", 0.41, 1.05, 1.90, 2.99, 4.37),
                        ("I-80 -> US-101", "GaVa", 0.44, 1.02, 1.87, 2.69, 3.81),
                        ("I-80 -> US-101", "SWIFT", 0.36, 0.92, 1.40, 2.24, 3.21),
                    ),
                ),
                Published(
                    "tab:crossdatasetUS101",
                    "NGSIM",
                    ("transfer", "model", *RMSE_COLUMNS),
                    (
                        ("US-101 -> I-80", "STDAN", 0.48, 1.13, 1.93, 2.94, 4.22),
                        ("US-101 -> I-80", "GaVa", 0.45, 1.09, 1.90, 2.63, 3.77),
                        ("US-101 -> I-80", "SWIFT", 0.35, 0.93, 1.37, 2.21, 3.18),
                    ),
                ),
            ),
        ),
        Experiment(
            "components",
            "Ablation of interaction reasoning (IR), static encoder (SE), dynamic encoder (DE), hybrid decoder (HD)",
            ("IR", "SE", "DE", "HD"),
            _components,
            (
                Published(
                    "tab:interaction_ablation",
                    "nuScenes",
                    ("IR", "SE", "DE", "HD", *NUSCENES_COLUMNS),
                    (
                        ("✓", "", "✓", "✓", 1.49, 3.32, 7.90),
                        ("✓", "✓", "", "✓", 1.30, 3.26, 7.58),
                        ("✓", "", "", "✓", 1.61, 3.53, 8.43),
                        ("", "✓", "✓", "✓", 1.27, 3.15, 7.37),
                        ("✓", "✓", "✓", "✓", 1.15, 2.89, 6.73),
                    ),
                ),
            ),
        ),
        Experiment(
            "fusion",
            "Fusion of the static and dynamic queries in the hybrid decoder",
            ("strategy",),
            _fusion,
            (
                Published(
                    "tab:ablation_fusion",
                    "nuScenes",
                    ("strategy", *NUSCENES_COLUMNS),
                    (
                        ("Add", 1.29, 3.18, 7.39),
                        ("Concatenation", 1.27, 3.23, 7.49),
                        ("Attention", 1.15, 2.89, 6.73),
                    ),
                ),
            ),
        ),
        Experiment(
            "structural_priors",
            "Flow Regime Encoder (FRE) and small-world interaction network (SWIN) under less data and noise",
            ("FRE", "SWIN", "train %", "noise rho"),
            _structure,
            (
                Published(
                    "tab:struct_setting_summary",
                    "nuScenes",
                    ("FRE", "SWIN", "train %", "noise rho", *NUSCENES_COLUMNS),
                    (
                        ("", "", "60", "0", 1.35, 3.37, 7.79),
                        ("", "✓", "60", "0", 1.27, 3.23, 7.54),
                        ("✓", "✓", "60", "0", 1.23, 3.15, 7.46),
                        ("", "", "100", "6", 1.61, 3.50, 8.36),
                        ("", "", "100", "3", 1.39, 3.34, 7.59),
                        ("✓", "✓", "100", "6", 1.31, 3.18, 7.26),
                        ("✓", "✓", "100", "0", 1.15, 2.89, 6.73),
                    ),
                ),
            ),
        ),
        Experiment(
            "loss_weights",
            "Loss weights lambda_a (trajectory), lambda_b (regime), lambda_c (interaction)",
            ("lambda_a", "lambda_b", "lambda_c"),
            _loss_weights,
            (
                Published(
                    "tab:lossweights_abalation",
                    "MoCAD",
                    ("lambda_a", "lambda_b", "lambda_c", *RMSE_COLUMNS),
                    (
                        ("1", "0.1", "0.1", 0.30, 0.68, 1.19, 1.91, 2.47),
                        ("0.5", "0.5", "0.5", 0.38, 0.72, 1.25, 2.11, 2.62),
                        ("1", "0.5", "0.5", 0.33, 0.65, 1.19, 1.87, 2.36),
                    ),
                ),
            ),
        ),
        Experiment(
            "connection_cost",
            "The exponent varphi of the connection cost (E_op, the learned graph's target)",
            ("varphi",),
            _connection_cost,
            (
                Published(
                    "tab:connectioncost",
                    "NGSIM",
                    ("varphi", *RMSE_COLUMNS),
                    (
                        ("1", 0.31, 0.85, 1.34, 2.04, 2.84),
                        ("2", 0.36, 0.85, 1.32, 1.99, 2.81),
                        ("3", 0.34, 0.80, 1.23, 1.98, 2.75),
                    ),
                ),
            ),
        ),
        Experiment(
            "accuracy",
            "Accuracy trained to convergence: SWIFT against fair baselines and its own ablations, mean over seeds",
            ("model", "seed", "evaluated on"),
            _accuracy,
            summary=accuracy_summary,
        ),
        Experiment(
            "sim_to_real",
            "Trained on the simulator, on the real data, and pretrained on the first then fine-tuned on the second",
            ("row", "seed", "evaluated on"),
            _sim_to_real,
            summary=sim_to_real_summary,
        ),
        Experiment(
            "flowadapt",
            "The alpha / beta / gamma grid per regime and one round of E_op built from it",
            ("E_op table",),
            _flowadapt,
            (
                Published(
                    "tab:flowadapt",
                    "datasets (the table names none)",
                    ("regime", "alpha", "beta", "gamma"),
                    (
                        ("free", "[0.4-0.5]", "[0.5-0.6]", "[0.6-0.7]"),
                        ("synchronized", "[0.7-0.8]", "[0.7-0.8]", "[0.3-0.4]"),
                        ("congested", "[0.8-0.9]", "[0.4-0.5]", "[0.4-0.5]"),
                    ),
                ),
            ),
        ),
    )
}
