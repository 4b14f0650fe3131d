"""The regime report's table: shares of free / synchronized / congested scenes of a dataset, overall and per
location (written by :mod:`swift_pyg.report_io`, drawn by :func:`swift_pyg.viz.plot_regimes`)."""

from __future__ import annotations

from collections import Counter
from typing import NamedTuple

import torch
from torch import Tensor
from torch_geometric.loader import DataLoader
from tqdm.auto import tqdm

from ..report_io import markdown_table
from .ovm import OptimalVelocityModel
from .statistics import REGIMES, SPACING_SOURCES, classify_regime, data_statistics, spacing_sources

#: The paper's published regime shares (free, synchronized, congested, in %), by dataset: for comparison only.
PUBLISHED_SHARES = {"ngsim": (90.48, 3.98, 5.54)}


class RegimeReport(NamedTuple):
    """``result`` (JSON-ready), the scene statistics ``stats [S, F]``, their ``regimes [S]`` and the ``table``."""

    result: dict
    stats: Tensor
    regimes: Tensor
    table: str


def regime_report(
    dataset,
    title: str = "",
    model: OptimalVelocityModel = OptimalVelocityModel(),
    batch_size: int = 512,
    progress: bool = True,
    published: tuple | None = None,
) -> RegimeReport:
    """Label every scene (:func:`classify_regime` with ``model``'s calibration) and count the regimes, overall and
    per location, with the source of the scenes' mean spacing (``spacing_source_shares``, of
    :data:`~swift_pyg.flow.statistics.SPACING_SOURCES`: the recording's spacings to the leaders, the counted
    density, the lane gaps); ``published`` (free, synchronized, congested shares in %, e.g.
    :data:`PUBLISHED_SHARES`) adds a row labelled as published, for comparison."""
    stats, regimes, sources, locations = [], [], [], []
    for batch in tqdm(DataLoader(dataset, batch_size=batch_size), desc="regime report", disable=not progress):
        s = data_statistics(batch)
        stats.append(s)
        regimes.append(classify_regime(s, model))
        sources.append(spacing_sources(batch))
        locations += list(batch.location)
    stats, regimes, sources = torch.cat(stats), torch.cat(regimes), torch.cat(sources)
    groups = {"overall": list(range(len(regimes)))}
    for loc in sorted(set(locations)):
        groups[f"location {loc}"] = [i for i, name in enumerate(locations) if name == loc]
    result = {
        "title": title,
        "scenes": len(regimes),
        "model": vars(model),
        "unstable_spacing_m": list(model.unstable_band()),
        "groups": {},
    }
    for name, idx in groups.items():
        counts = Counter(regimes[idx].tolist())
        result["groups"][name] = {
            "scenes": len(idx),
            **{f"{r}_share": counts[i] / len(idx) for i, r in enumerate(REGIMES)},
            "mean_speed": float(stats[idx, 0].mean()),
            "mean_spacing": float(stats[idx, 3].mean()),
            "spacing_source_shares": {
                k: v / len(idx) for k, v in Counter(SPACING_SOURCES[i] for i in sources[idx].tolist()).items()
            },
        }
    header = ["group", "scenes", "free", "synchronized", "congested", "mean speed (m/s)", "mean spacing (m)",
              "spacing from"]  # fmt: skip
    rows = [
        [
            name,
            g["scenes"],
            *(f"{100 * g[f'{r}_share']:.2f} %" for r in REGIMES),
            f"{g['mean_speed']:.1f}",
            f"{g['mean_spacing']:.1f}",
            ", ".join(f"{k} {100 * v:.0f} %" for k, v in g["spacing_source_shares"].items()),
        ]
        for name, g in result["groups"].items()
    ]
    if published is not None:
        result["published_shares_percent"] = list(published)
        rows.append(["published (the paper)", "", *(f"{p:.2f} %" for p in published), "", "", ""])
    return RegimeReport(result, stats, regimes, markdown_table(header, rows))
