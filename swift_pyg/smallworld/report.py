"""The graph report's tables: small-world metrics of E_op versus baseline graphs over the scenes of a dataset
(written by :mod:`swift_pyg.report_io`, drawn by :func:`swift_pyg.viz.plot_graph_metrics`)."""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np
import torch
from torch_geometric.loader import DataLoader
from tqdm.auto import tqdm

from ..edges import RADIUS_M, complete_edges, knn_edges, radius_edges
from ..flow.statistics import REGIMES
from ..report_io import markdown_table
from .graph import small_world_edges
from .metrics import batch_graph_metrics
from .spec import SmallWorldSpec

SUMMARY_KEYS = ("clustering", "path_length", "lcc_share", "degree_mean", "directed_clustering", "sigma", "omega")


class GraphReport(NamedTuple):
    """``result`` (settings and per-group summaries, JSON-ready), ``metrics`` (graph name -> per-scene rows of
    :func:`~.metrics.graph_metrics`) and the Markdown ``table``."""

    result: dict
    metrics: dict
    table: str


def scene_graphs(batch, radius: float, k: int, generator, spec: SmallWorldSpec) -> dict:
    """E_op (``batch.edge_index`` where a transform cached it) and the baselines of a batch."""
    e_op = batch.edge_index if "edge_index" in batch else small_world_edges(batch, spec, generator)
    return {
        "E_op": e_op,
        f"radius {radius:g} m": radius_edges(batch.pos, batch.batch, radius),
        f"{k}-NN": knn_edges(batch.pos, batch.batch, k),
        "complete": complete_edges(batch.pos, batch.batch),
    }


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


#: Scenes of at least this many agents get groups of their own: a graph of a few nodes cannot be a small world.
LARGE_SCENES = (10, 30)


def _groups(scenes: list[dict]) -> dict[str, list[int]]:
    """Scene indices per group: overall, per density quartile (agents per scene window), scenes of at least
    :data:`LARGE_SCENES` agents, per regime, per location (recording, or the simulator's scenario)."""
    agents = np.array([s["agents"] for s in scenes])
    groups = {"overall": list(range(len(scenes)))}
    edges = np.unique(np.quantile(agents, [0, 0.25, 0.5, 0.75, 1.0]))
    for q, (lo, hi) in enumerate(zip(edges[:-1], edges[1:], strict=True)):
        last = q == len(edges) - 2
        members = np.flatnonzero((agents >= lo) & ((agents <= hi) if last else (agents < hi)))
        groups[f"density {lo:g}-{hi:g} agents"] = members.tolist()
    for size in LARGE_SCENES:
        groups[f">= {size} agents"] = np.flatnonzero(agents >= size).tolist()
    for r, name in enumerate(REGIMES):
        members = [i for i, s in enumerate(scenes) if s.get("regime") == r]
        if members:
            groups[f"regime {name}"] = members
    for location in sorted({s["location"] for s in scenes if s.get("location")}):
        groups[f"location {location}"] = [i for i, s in enumerate(scenes) if s.get("location") == location]
    return {name: idx for name, idx in groups.items() if idx}


def graph_report(
    dataset,
    spec: SmallWorldSpec = SmallWorldSpec(),
    title: str = "",
    max_scenes: int | None = None,
    batch_size: int = 64,
    radius: float = RADIUS_M,
    k: int = 3,
    seed: int = 0,
    progress: bool = True,
) -> GraphReport:
    """The small-world metrics of E_op (cached on the scenes, else built by ``spec``) and of the radius,
    k-NN and complete graphs, overall, per density quartile and per regime."""
    if max_scenes is None or len(dataset) <= max_scenes:
        subset = dataset
    else:  # evenly spread over the dataset (its recordings and scenarios), deterministic
        subset = [dataset[int(i)] for i in torch.linspace(0, len(dataset) - 1, max_scenes).round().long()]
    generator = torch.Generator().manual_seed(seed)
    scenes, metrics = [], {}
    for batch in tqdm(DataLoader(subset, batch_size=batch_size), desc="graph report", disable=not progress):
        counts = torch.bincount(batch.batch, minlength=batch.num_graphs).tolist()
        regimes = batch.regime.tolist() if "regime" in batch else [None] * batch.num_graphs
        locations = list(batch.location) if "location" in batch else [None] * batch.num_graphs
        scenes += [{"agents": c, "regime": r, "location": loc}
                   for c, r, loc in zip(counts, regimes, locations, strict=True)]  # fmt: skip
        for name, edge_index in scene_graphs(batch, radius, k, generator, spec).items():
            metrics.setdefault(name, []).extend(batch_graph_metrics(edge_index, batch.batch))
    groups = _groups(scenes)
    result = {
        "title": title,
        "scenes": len(scenes),
        "settings": {"radius_m": radius, "k": k, "seed": seed, "graph": spec.to_dict()},
        "groups": {
            g: {name: _summarise([rows[i] for i in idx]) for name, rows in metrics.items()} for g, idx in groups.items()
        },
    }
    return GraphReport(result, metrics, graph_table(result))


def graph_table(result: dict) -> str:
    """The Markdown table of a graph report's ``result``."""
    header = [
        "group",
        "graph",
        "scenes",
        "C",
        "L (LCC)",
        "LCC share",
        "degree",
        "sigma median (defined)",
        "omega median",
    ]
    rows = [
        [
            group,
            name,
            s["scenes"],
            s["clustering_mean"],
            s["path_length_mean"],
            s["lcc_share_mean"],
            s["degree_mean_mean"],
            f"{s['sigma_median']:.2f} ({s['sigma_defined']})",
            s["omega_median"],
        ]
        for group, graphs in result["groups"].items()
        for name, s in graphs.items()
    ]
    return markdown_table(header, rows)
