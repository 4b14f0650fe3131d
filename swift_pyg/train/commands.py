"""``swift-pyg train / evaluate / predict / plot``."""
from __future__ import annotations

import json
import sys
import time
from pathlib import Path

import torch
from torch_geometric.data import Batch

from ..data import load_scene_data, to_world
from ..data.scene import SceneError
from ..models import SWIFTOutput, modes
from .evaluate import evaluate
from .models import build_model

def _fail(message: str):
    sys.exit(f"swift-pyg: error: {message}")


def _overrides(args) -> list[str]:
    flags = {"trainer.devices": args.devices, "trainer.max_epochs": args.epochs, "trainer.max_time": args.max_time}
    return [*args.overrides, *(f"{k}={v}" for k, v in flags.items() if v is not None)]


def cmd_train(args):
    from .config import ConfigError, load_config
    from .fit import train
    try:
        config = load_config(args.config, _overrides(args))
        start = time.perf_counter()
        summary = train(config, args.out, resume=args.resume)
    except (ConfigError, FileNotFoundError, FileExistsError) as error:
        _fail(str(error))
    test = summary["test"]
    print(f"trained {summary['epochs']} epochs ({summary['global_step']} steps) in "
          f"{time.perf_counter() - start:.0f} s; checkpoint {summary['checkpoint']}")
    print("test: " + ", ".join(f"{k.removeprefix('test_')} {v:.3f}" for k, v in test.items()))


def _checkpoint(args) -> tuple[torch.nn.Module, dict, dict]:
    """Model, hyper-parameters and run configuration of ``--checkpoint``: the one it was trained with, or
    ``--config`` (which must agree with it on the model), with the overrides applied."""
    from .config import ConfigError, apply_overrides, load_config
    from .fit import load_model
    try:
        model, hparams = load_model(args.checkpoint)
        config = hparams.get("run_config")
        if config is not None and not args.config:
            config = apply_overrides(config, args.overrides)
        if args.config:
            given = load_config(args.config, args.overrides)
            if config is not None and given["model"] != config["model"]:
                diff = sorted(k for k in set(given["model"]["config"]) | set(config["model"]["config"])
                              if given["model"]["config"].get(k) != config["model"]["config"].get(k))
                _fail(f"checkpoint {args.checkpoint} was trained with another model configuration than "
                      f"{args.config} (model.name {config['model']['name']!r} vs {given['model']['name']!r}; "
                      f"differing model.config keys: {diff})")
            config = given
    except (ConfigError, FileNotFoundError, ValueError) as error:
        _fail(str(error))
    return model, hparams, config


def _markdown(rows: dict[str, dict]) -> str:
    first = next(iter(rows.values()))
    head = "| model | group | windows | " + " | ".join(f"RMSE {h} s" for h in first["horizons_s"]) + \
        " | minADE | minFDE |"
    lines = [head, "|" + "---|" * (len(first["horizons_s"]) + 5)]
    for name, r in rows.items():
        for group, g in [("all", r), *r.get("per_regime", {}).items()]:
            lines.append(f"| {name} | {group} | {g['n_windows']} | " + " | ".join(f"{v:.2f}" for v in g["rmse"])
                         + f" | {g['min_ade']:.2f} | {g['min_fde']:.2f} |")
    return "\n".join(lines)


def evaluation_table(models: dict, dataset, out: Path | None = None, title: str = "") -> dict:
    """Evaluate every model on ``dataset``; print, and write ``metrics.json`` / ``metrics.md`` into ``out``."""
    rows = {name: evaluate(model, dataset) for name, model in models.items()}
    table = _markdown(rows)
    print(table)
    if out is not None:
        out.mkdir(parents=True, exist_ok=True)
        (out / "metrics.json").write_text(json.dumps({"title": title, "models": rows}, indent=2))
        (out / "metrics.md").write_text(f"# {title}\n\n{table}\n")
        print(f"wrote {out / 'metrics.json'} and {out / 'metrics.md'}")
    return rows


def cmd_evaluate(args):
    from .data import make_dataset
    model, hparams, config = _checkpoint(args)
    if config is None:
        _fail(f"checkpoint {args.checkpoint} carries no run configuration; pass --config")
    dataset = make_dataset(config["data"], args.split, config["seed"])
    baseline = build_model("constant_velocity", {}, hparams["horizon"], hparams["dt"])
    evaluation_table({hparams["model"]: model, "constant_velocity": baseline}, dataset,
                     Path(args.out) if args.out else None, f"{config['data']['source']} {args.split}")


def _model(args) -> tuple[torch.nn.Module, str, dict | None]:
    """The model of ``--checkpoint`` (its name, run configuration), or constant velocity without one."""
    if args.checkpoint:
        model, hparams, config = _checkpoint(args)
        return model, hparams["model"], config
    from .config import ConfigError, load_config, window_config
    try:
        config = load_config(args.config, args.overrides)
    except ConfigError as error:
        _fail(str(error))
    window = window_config(config)
    return build_model("constant_velocity", {}, window.fut_steps, 1.0 / window.hz), "constant_velocity", config


def _scene(args, config):
    from .data import make_dataset
    if args.scene:
        try:
            return load_scene_data(args.scene)
        except (SceneError, FileNotFoundError) as error:
            _fail(str(error))
    dataset = make_dataset(config["data"], args.split, config["seed"], log=False)
    if not 0 <= args.index < len(dataset):
        _fail(f"--index {args.index}: the {args.split} split has {len(dataset)} scenes")
    return dataset[args.index]


def predict_scene(model, data) -> tuple[dict, object]:
    """The K trajectories (world frame) and probabilities of every agent of ``data``, as a JSON-ready dict."""
    batch = Batch.from_data_list([data])
    with torch.inference_mode():
        out = model(batch)
    trajectory, prob = modes(out)
    origin = batch.origin if "origin" in batch else torch.zeros(1, 2)
    theta = batch.theta if "theta" in batch else torch.zeros(1)
    world = to_world(trajectory, origin.view(1, 1, 1, 2), theta.view(1, 1, 1))
    ids = batch.agent_id.tolist() if "agent_id" in batch else list(range(batch.num_nodes))
    agents = [{"agent_id": int(ids[n]), "target": bool(batch.target_mask[n]),
               "modes": [{"probability": float(prob[n, k]), "trajectory": world[n, k].tolist()}
                         for k in prob[n].argsort(descending=True).tolist()]} for n in range(batch.num_nodes)]
    return {"frame": "world", "dt": float(batch.dt.view(-1)[0]), "agents": agents}, out


def cmd_predict(args):
    model, _, config = _model(args)
    result, _ = predict_scene(model, _scene(args, config))
    text = json.dumps(result, indent=1)
    if args.out:
        Path(args.out).write_text(text)
        print(f"wrote {args.out}: {len(result['agents'])} agents, {len(result['agents'][0]['modes'])} modes each")
    else:
        print(text)


def plot_scene(model, data, path: str | Path, title: str = "") -> None:
    """PNG of one scene in its own frame: history, ground truth, the K modes, the interaction graph."""
    from ..viz import plot_prediction
    _, out = predict_scene(model, data)
    trajectory, prob = modes(out)
    edges = out.edge_index if isinstance(out, SWIFTOutput) else data.get("edge_index")
    plot_prediction(path, data.x[..., :2].numpy(), data.x_mask.numpy(), trajectory.numpy(), prob.numpy(),
                    data.target_mask.numpy(), data.get("y").numpy() if "y" in data else None,
                    data.y_mask.numpy() if "y_mask" in data else None,
                    None if edges is None else edges.numpy(),
                    data.lane_pos.numpy() if "lane_pos" in data else None,
                    data.lane_mask.numpy() if "lane_mask" in data else None, title)


def cmd_plot(args):
    model, name, config = _model(args)
    data = _scene(args, config)
    plot_scene(model, data, args.out, title=f"{name}: {args.scene or f'{args.split} scene {args.index}'}")
    print(f"wrote {args.out}")


def add_parsers(sub) -> None:
    p = sub.add_parser("train", help="train a model from a YAML configuration (Lightning; CPU or CUDA, DDP)")
    p.add_argument("--config", default=None, help="YAML file (configs/sim.yaml, configs/ngsim.yaml)")
    p.add_argument("--out", required=True, help="run folder: checkpoints, CSV logs, config.yaml, test.json")
    p.add_argument("--resume", action="store_true", help="continue the run in --out from its last checkpoint")
    p.add_argument("--devices", type=int, default=None, help="processes (DDP) or GPUs; trainer.devices")
    p.add_argument("--epochs", type=int, default=None, help="trainer.max_epochs")
    p.add_argument("--max-time", default=None, help="trainer.max_time, DD:HH:MM:SS")
    p.add_argument("overrides", nargs="*", help="key.sub=value pairs overriding the configuration")
    p.set_defaults(func=cmd_train)

    p = sub.add_parser("evaluate", help="metrics of a checkpoint (and constant velocity), overall and per regime")
    p.add_argument("--checkpoint", required=True)
    p.add_argument("--config", default=None, help="default: the configuration saved in the checkpoint")
    p.add_argument("--split", choices=("train", "val", "test"), default="test")
    p.add_argument("--out", default=None, help="folder for metrics.json / metrics.md")
    p.add_argument("overrides", nargs="*", help="key.sub=value pairs (e.g. data.root=...)")
    p.set_defaults(func=cmd_evaluate)

    for name, helptext in (("predict", "K trajectories with probabilities of every agent of a scene, as JSON"),
                           ("plot", "PNG of a scene: history, ground truth, the K modes, the interaction graph")):
        p = sub.add_parser(name, help=helptext)
        p.add_argument("--checkpoint", default=None, help="a training checkpoint (default: constant velocity)")
        p.add_argument("--config", default=None, help="without --checkpoint: the dataset's configuration")
        p.add_argument("--scene", default=None, help="scene file (.json of Scene fields, or a saved Data .pt)")
        p.add_argument("--split", choices=("train", "val", "test"), default="test",
                       help="without --scene: a scene of the checkpoint's (or --config's) dataset")
        p.add_argument("--index", type=int, default=0)
        p.add_argument("--out", default=None if name == "predict" else "prediction.png")
        p.add_argument("overrides", nargs="*", help="key.sub=value pairs (e.g. data.source=commonroad data.raw=DIR)")
        p.set_defaults(func=cmd_predict if name == "predict" else cmd_plot)
