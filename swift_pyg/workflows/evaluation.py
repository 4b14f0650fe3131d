"""``swift-pyg evaluate``: models on a split of a dataset, overall and per flow regime, as a table and JSON."""

from __future__ import annotations

from pathlib import Path

import torch

from ..checkpoint import load_run
from ..config import dataset_from_config, load_config
from ..config import protocol as run_protocol
from ..models.registry import build_model
from ..protocol import Protocol, metric_name
from ..report_io import markdown_table, write_report
from ..train.evaluate import evaluate


def model_or_constant_velocity(
    checkpoint: str | None, config_path: str | None = None, overrides=()
) -> tuple[torch.nn.Module, str, dict]:
    """The model of ``checkpoint`` (its name, run configuration), or constant velocity on ``config_path``'s
    protocol without one."""
    if checkpoint:
        model, hparams, config = load_run(checkpoint, config_path, overrides)
        return model, hparams["model"], config
    config = load_config(config_path, overrides)
    return build_model("constant_velocity", {}, run_protocol(config)), "constant_velocity", config


def metrics_markdown(rows: dict[str, dict], protocol: Protocol) -> str:
    """One line per model and group (all, then each regime) of :func:`~.evaluate.evaluate` results."""
    names = [metric_name("min_ade", k) for k in protocol.ade_k] + [metric_name("min_fde", k) for k in protocol.fde_k]
    header = ["model", "group", "windows", *(f"RMSE {h} s" for h in protocol.rmse_horizons), *names]
    lines = [
        [name, group, g["n_windows"], *g["rmse"], *(g[n] for n in names)]
        for name, r in rows.items()
        for group, g in [("all", r), *r.get("per_regime", {}).items()]
    ]
    return markdown_table(header, lines)


def evaluation_table(models: dict, dataset, protocol: Protocol, out: Path | None = None, title: str = "") -> dict:
    """Evaluate every model on ``dataset``; print, and write ``metrics.json`` / ``metrics.md`` into ``out``."""
    rows = {name: evaluate(model, dataset, protocol) for name, model in models.items()}
    table = metrics_markdown(rows, protocol)
    print(table)
    if out is not None:
        write_report(out, "metrics", {"title": title, "protocol": protocol.name, "models": rows}, table, title)
        print(f"wrote {out / 'metrics.json'} and {out / 'metrics.md'}")
    return rows


def evaluate_checkpoint(
    checkpoint: str, config_path: str | None = None, overrides=(), split: str = "test", out: str | None = None
) -> dict:
    """A checkpoint and constant velocity on a split of its dataset (or ``config_path``'s)."""
    model, hparams, config = load_run(checkpoint, config_path, overrides)
    if config is None:
        raise ValueError(f"checkpoint {checkpoint} carries no run configuration; pass --config")
    dataset = dataset_from_config(config, split)
    p = run_protocol(config)
    baseline = build_model("constant_velocity", {}, p)
    return evaluation_table(
        {hparams["model"]: model, "constant_velocity": baseline},
        dataset,
        p,
        Path(out) if out else None,
        f"{config['data']['source']} {split}",
    )
