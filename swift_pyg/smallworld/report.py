"""The graph report: small-world metrics of E_op versus baseline graphs over the scenes of a dataset."""
from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import torch
from torch_geometric.loader import DataLoader
from tqdm.auto import tqdm

from ..flow.statistics import REGIMES
from .anneal import AnnealSchedule
from .baselines import complete_edges, knn_edges, radius_edges
from .graph import small_world_edges
from .metrics import batch_graph_metrics

SUMMARY_KEYS = ("clustering", "path_length", "lcc_share", "degree_mean", "directed_clustering", "sigma", "omega")


def scene_graphs(batch, radius: float, k: int, generator, **small_world) -> dict:
    """E_op (``batch.edge_index`` where a transform cached it) and the baselines of a batch."""
    e_op = batch.edge_index if "edge_index" in batch else small_world_edges(batch, generator=generator, **small_world)
    return {"E_op": e_op, f"radius {radius:g} m": radius_edges(batch.pos, batch.batch, radius),
            f"{k}-NN": knn_edges(batch.pos, batch.batch, k), "complete": complete_edges(batch.pos, batch.batch)}


def _summarise(rows: list[dict]) -> dict:
    out = {"scenes": len(rows)}
    for key in SUMMARY_KEYS:
        values = np.array([r[key] for r in rows], dtype=float)
        defined = values[~np.isnan(values)]
        out[f"{key}_mean"] = float(defined.mean()) if len(defined) else math.nan
        if key in ("sigma", "omega"):
            out[f"{key}_median"] = float(np.median(defined)) if len(defined) else math.nan
            out[f"{key}_defined"] = int(len(defined))
    return out


def _groups(scenes: list[dict]) -> dict[str, list[int]]:
    """Scene indices per group: overall, per density quartile (agents per scene window), per regime."""
    agents = np.array([s["agents"] for s in scenes])
    groups = {"overall": list(range(len(scenes)))}
    edges = np.unique(np.quantile(agents, [0, 0.25, 0.5, 0.75, 1.0]))
    for q, (lo, hi) in enumerate(zip(edges[:-1], edges[1:], strict=True)):
        last = q == len(edges) - 2
        members = np.flatnonzero((agents >= lo) & ((agents <= hi) if last else (agents < hi)))
        groups[f"density {lo:g}-{hi:g} agents"] = members.tolist()
    for r, name in enumerate(REGIMES):
        members = [i for i, s in enumerate(scenes) if s.get("regime") == r]
        if members:
            groups[f"regime {name}"] = members
    return {name: idx for name, idx in groups.items() if idx}


def graph_report(dataset, out: str | Path, title: str = "", max_scenes: int | None = None, batch_size: int = 64,
                 radius: float = 15.0, k: int = 3, schedule: AnnealSchedule = AnnealSchedule(), seed: int = 0,
                 progress: bool = True, **small_world) -> dict:
    """Compute, print and write (JSON, Markdown, PNG) the small-world metrics of E_op and the baselines.

    ``small_world`` holds keyword arguments of :func:`~.graph.small_world_edges` (alpha, beta, varphi, ...).
    """
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    subset = dataset if max_scenes is None else dataset[:max_scenes]
    generator = torch.Generator().manual_seed(seed)
    scenes, metrics = [], {}
    for batch in tqdm(DataLoader(subset, batch_size=batch_size), desc="graph report", disable=not progress):
        counts = torch.bincount(batch.batch, minlength=batch.num_graphs).tolist()
        regimes = batch.regime.tolist() if "regime" in batch else [None] * batch.num_graphs
        scenes += [{"agents": c, "regime": r} for c, r in zip(counts, regimes, strict=True)]
        for name, edge_index in scene_graphs(batch, radius, k, generator, schedule=schedule, **small_world).items():
            metrics.setdefault(name, []).extend(batch_graph_metrics(edge_index, batch.batch))
    groups = _groups(scenes)
    result = {"title": title, "scenes": len(scenes), "settings": {"radius_m": radius, "k": k, "seed": seed,
              "schedule": vars(schedule), **{key: str(v) for key, v in small_world.items()}},
              "groups": {g: {name: _summarise([rows[i] for i in idx]) for name, rows in metrics.items()}
                         for g, idx in groups.items()}}
    table = markdown_table(result)
    print(table)
    (out / "graph_report.json").write_text(json.dumps(result, indent=2))
    (out / "graph_report.md").write_text(f"# Graph report{': ' + title if title else ''}\n\n{table}\n")
    plot_histograms(metrics, out / "graph_report.png", title)
    return result


def markdown_table(result: dict) -> str:
    head = ("| group | graph | scenes | C | L (LCC) | LCC share | degree | sigma median (defined) | omega median |\n"
            "|---|---|---|---|---|---|---|---|---|")
    lines = [head]
    for group, graphs in result["groups"].items():
        for name, s in graphs.items():
            lines.append(f"| {group} | {name} | {s['scenes']} | {s['clustering_mean']:.3f} | {s['path_length_mean']:.2f} "
                         f"| {s['lcc_share_mean']:.2f} | {s['degree_mean_mean']:.2f} | {s['sigma_median']:.2f} "
                         f"({s['sigma_defined']}) | {s['omega_median']:.2f} |")
    return "\n".join(lines)


def plot_histograms(metrics: dict, path: Path, title: str = ""):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    keys = ("clustering", "path_length", "sigma")
    fig, axes = plt.subplots(1, len(keys), figsize=(12, 3.6))
    for ax, key in zip(axes, keys, strict=True):
        for name, rows in metrics.items():
            values = np.array([r[key] for r in rows], dtype=float)
            values = values[np.isfinite(values)]
            if len(values):
                ax.hist(values, bins=30, histtype="step", label=f"{name} ({len(values)})")
        ax.set(xlabel=key.replace("_", " "), ylabel="scenes")
    axes[0].legend(fontsize=7)
    fig.suptitle(title or "interaction graphs")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
