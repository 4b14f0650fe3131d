"""``swift-pyg predict`` and ``plot``: one scene's K trajectories and probabilities as JSON or a figure, and the
models side by side on a scene of each flow regime."""

from __future__ import annotations

import json
from pathlib import Path

import torch
from torch_geometric.data import Batch

from ..config import dataset_from_config, protocol
from ..data import FOLLOW_BATCH, load_scene_data, to_world
from ..data.scene import SceneError
from ..flow.statistics import REGIMES
from .evaluation import model_or_constant_velocity


def scene_of(scene: str | None, config: dict, split: str = "test", index: int = 0):
    """A scene file (``.json`` of Scene fields or a saved ``Data``), sampled as the configuration's protocol says
    (else an error naming the file), else scene ``index`` of the split."""
    if scene:
        data = load_scene_data(scene)
        p = protocol(config)
        dt, steps = float(data.dt.view(-1)[0]) if torch.is_tensor(data.dt) else float(data.dt), data.x.size(1)
        if abs(dt - p.dt) > 1e-6 or steps != p.hist_steps + 1:
            raise SceneError(f"{scene}: sampled every {dt:g} s with {steps} history steps; the model's protocol "
                             f"{p.name!r} takes {p.dt:g} s and {p.hist_steps + 1} steps")  # fmt: skip
        return data
    dataset = dataset_from_config(config, split, log=False)
    if not 0 <= index < len(dataset):
        raise ValueError(f"--index {index}: the {split} split has {len(dataset)} scenes")
    return dataset[index]


def predict_scene(model, data) -> tuple[dict, object]:
    """The K trajectories (world frame) and probabilities of every agent of ``data``, as a JSON-ready dict."""
    batch = Batch.from_data_list([data], follow_batch=FOLLOW_BATCH)
    with torch.inference_mode():
        out = model(batch)
    trajectory, prob = out.trajectory, out.prob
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
    trajectory, prob = out.trajectory, out.prob
    edges = data.get("edge_index") if out.edge_index is None else out.edge_index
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


def _labelled(checkpoint: str | None) -> tuple[str | None, str | None]:
    """``LABEL=PATH`` -> (label, path); a plain path (or ``None``) -> (None, path)."""
    if checkpoint and "=" in checkpoint and not Path(checkpoint).exists():
        label, path = checkpoint.split("=", 1)
        return label, path
    return None, checkpoint


def plot_checkpoints(
    checkpoints, out: str | Path, config_path=None, overrides=(), split: str = "test", scene: str | None = None,
    index: int = 0, per_regime: bool = False,
) -> None:  # fmt: skip
    """``swift-pyg plot``: one checkpoint's prediction on a scene (a file, else scene ``index`` of ``split``), or
    with ``per_regime`` several checkpoints (each ``LABEL=PATH`` or a path, labelled by its run folder) side by
    side on a scene of each flow regime. No checkpoint: constant velocity."""
    checkpoints = list(checkpoints or [None])
    if per_regime:
        labels, paths = zip(*map(_labelled, checkpoints))
        loaded = [model_or_constant_velocity(c, config_path, overrides) for c in paths]
        names = [label or (Path(c).parent.parent.name if c else name)
                 for label, c, (_, name, _) in zip(labels, paths, loaded)]  # fmt: skip
        if len(set(names)) < len(names):
            names = [f"{i}: {n}" for i, n in enumerate(names)]
        dataset = dataset_from_config(loaded[0][2], split, log=False)
        chosen = plot_by_regime({n: m for n, (m, _, _) in zip(names, loaded)}, dataset, out)
        print(f"wrote {out} ({', '.join(names)}): {', '.join(f'{r} scene {i}' for r, i in chosen.items())}")
        return
    if len(checkpoints) > 1:
        raise ValueError("several --checkpoint: side by side with --per-regime")
    model, name, config = model_or_constant_velocity(checkpoints[0], config_path, overrides)
    title = f"{name}: {scene or f'{split} scene {index}'}"
    plot_scene(model, scene_of(scene, config, split, index), out, title=title)
    print(f"wrote {out}")
