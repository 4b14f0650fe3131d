"""The workflows behind ``swift-pyg train / evaluate / predict / plot``: checkpoints and configurations in,
tables, JSON and plots out. They raise (``ConfigError``, ``ValueError``, ``FileNotFoundError``) where the
command line prints an error; nothing here parses arguments or exits."""

from __future__ import annotations

import json
from pathlib import Path

import torch
from torch_geometric.data import Batch

from ..data import FOLLOW_BATCH, load_scene_data, to_world
from ..flow.statistics import REGIMES
from ..models import SWIFTOutput, modes
from ..protocol import Protocol, metric_name
from ..report_io import markdown_table, write_report
from .config import apply_overrides, load_config
from .config import protocol as run_protocol
from .evaluate import evaluate
from .models import build_model


def checkpoint_model(
    checkpoint: str | Path, config_path: str | None = None, overrides=()
) -> tuple[torch.nn.Module, dict, dict | None]:
    """Model, hyper-parameters and run configuration of a checkpoint: the configuration it was trained with,
    or ``config_path`` (which must agree with it on the model), with the overrides applied."""
    from .fit import load_model

    model, hparams = load_model(checkpoint)
    config = hparams.get("run_config")
    if config is not None and not config_path:
        config = apply_overrides(config, overrides)
    if config_path:
        given = load_config(config_path, overrides)
        if config is not None and given["model"] != config["model"]:
            diff = sorted(
                k
                for k in set(given["model"]["config"]) | set(config["model"]["config"])
                if given["model"]["config"].get(k) != config["model"]["config"].get(k)
            )
            raise ValueError(
                f"checkpoint {checkpoint} was trained with another model configuration than "
                f"{config_path} (model.name {config['model']['name']!r} vs {given['model']['name']!r}; "
                f"differing model.config keys: {diff})"
            )
        config = given
    return model, hparams, config


def model_or_constant_velocity(
    checkpoint: str | None, config_path: str | None = None, overrides=()
) -> tuple[torch.nn.Module, str, dict]:
    """The model of ``checkpoint`` (its name, run configuration), or constant velocity on ``config_path``'s
    protocol without one."""
    if checkpoint:
        model, hparams, config = checkpoint_model(checkpoint, config_path, overrides)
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
    from .datasets import dataset_from_config

    model, hparams, config = checkpoint_model(checkpoint, config_path, overrides)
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


def scene_of(scene: str | None, config: dict, split: str = "test", index: int = 0):
    """A scene file (``.json`` of Scene fields or a saved ``Data``), else scene ``index`` of the split."""
    from .datasets import dataset_from_config

    if scene:
        return load_scene_data(scene)
    dataset = dataset_from_config(config, split, log=False)
    if not 0 <= index < len(dataset):
        raise ValueError(f"--index {index}: the {split} split has {len(dataset)} scenes")
    return dataset[index]


def predict_scene(model, data) -> tuple[dict, object]:
    """The K trajectories (world frame) and probabilities of every agent of ``data``, as a JSON-ready dict."""
    batch = Batch.from_data_list([data], follow_batch=FOLLOW_BATCH)
    with torch.inference_mode():
        out = model(batch)
    trajectory, prob = modes(out)
    origin = batch.origin if "origin" in batch else torch.zeros(1, 2)
    theta = batch.theta if "theta" in batch else torch.zeros(1)
    world = to_world(trajectory, origin.view(1, 1, 1, 2), theta.view(1, 1, 1))
    ids = batch.agent_id.tolist() if "agent_id" in batch else list(range(batch.num_nodes))
    agents = [
        {
            "agent_id": int(ids[n]),
            "target": bool(batch.target_mask[n]),
            "modes": [
                {"probability": float(prob[n, k]), "trajectory": world[n, k].tolist()}
                for k in prob[n].argsort(descending=True).tolist()
            ],
        }
        for n in range(batch.num_nodes)
    ]
    return {"frame": "world", "dt": float(batch.dt.view(-1)[0]), "agents": agents}, out


def write_prediction(model, data, out: str | None) -> dict:
    """:func:`predict_scene` as JSON into ``out`` (printed without it)."""
    result, _ = predict_scene(model, data)
    text = json.dumps(result, indent=1)
    if out:
        Path(out).write_text(text)
        print(f"wrote {out}: {len(result['agents'])} agents, {len(result['agents'][0]['modes'])} modes each")
    else:
        print(text)
    return result


def prediction_panel(model, data, title: str = "") -> dict:
    """One scene's prediction by ``model`` as a panel of :func:`~swift_pyg.viz.plot_predictions`."""
    _, out = predict_scene(model, data)
    trajectory, prob = modes(out)
    edges = out.edge_index if isinstance(out, SWIFTOutput) else data.get("edge_index")
    arrays = (
        data.x[..., :2].numpy(),
        data.x_mask.numpy(),
        trajectory.numpy(),
        prob.numpy(),
        data.target_mask.numpy(),
        data.get("y").numpy() if "y" in data else None,
        data.y_mask.numpy() if "y_mask" in data else None,
        None if edges is None else edges.numpy(),
        data.lane_pos.numpy() if "lane_pos" in data else None,
        data.lane_mask.numpy() if "lane_mask" in data else None,
    )
    return {"arrays": arrays, "title": title}


def plot_scene(model, data, path: str | Path, title: str = "") -> None:
    """PNG of one scene in its own frame: history, ground truth, the K modes, the interaction graph."""
    from ..viz import plot_prediction

    panel = prediction_panel(model, data, title)
    plot_prediction(path, *panel["arrays"], title=panel["title"])


def regime_scenes(dataset, max_scenes: int = 500) -> dict[str, int]:
    """Per flow regime, the index of the scene with the most scored agents among the regime's first
    ``max_scenes`` scenes of ``dataset`` (regimes without scenes are left out)."""
    found: dict[str, list[tuple[int, int]]] = {}
    for i in range(len(dataset)):
        data = dataset[i]
        if "regime" not in data:
            raise ValueError("a plot per regime needs scenes with regime labels (FlowRegimeLabel)")
        name = REGIMES[int(data.regime.view(-1)[0])]
        if len(found.setdefault(name, [])) < max_scenes:
            found[name].append((int(data.target_mask.sum()), i))
    return {name: max(found[name], key=lambda t: (t[0], -t[1]))[1] for name in REGIMES if name in found}


def plot_by_regime(models: dict, dataset, path: str | Path, max_scenes: int = 500) -> dict[str, int]:
    """PNG comparing ``models`` (name -> model) side by side on one scene of each flow regime (rows), the
    regime-wise qualitative comparison of the paper (SWIFT against SWIFT*); returns the scenes' indices."""
    from ..viz import plot_predictions

    chosen = regime_scenes(dataset, max_scenes)
    panels = [
        [prediction_panel(model, dataset[i], f"{name}: {regime}, scene {i}") for name, model in models.items()]
        for regime, i in chosen.items()
    ]
    plot_predictions(path, panels)
    return chosen
