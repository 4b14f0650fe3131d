"""The regime report: shares of free / synchronized / congested scenes of a dataset, overall and per location."""
from __future__ import annotations

import json
from collections import Counter
from pathlib import Path

import numpy as np
import torch
from torch_geometric.loader import DataLoader
from tqdm.auto import tqdm

from .ovm import OptimalVelocityModel
from .statistics import REGIMES, STAT_NAMES, classify_regime, scene_statistics

COLOURS = {"free": "tab:green", "synchronized": "tab:orange", "congested": "tab:red"}


def regime_report(dataset, out: str | Path, title: str = "", model: OptimalVelocityModel = OptimalVelocityModel(),
                  batch_size: int = 512, progress: bool = True) -> dict:
    """Label every scene (:func:`classify_regime`), print and write the shares (JSON, Markdown) and a
    speed-density scatter PNG coloured by regime."""
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    stats, regimes, locations = [], [], []
    for batch in tqdm(DataLoader(dataset, batch_size=batch_size), desc="regime report", disable=not progress):
        s = scene_statistics(batch.x, batch.x_mask, batch.batch, batch.dt)
        stats.append(s)
        regimes.append(classify_regime(s, model))
        locations += list(batch.location)
    stats, regimes = torch.cat(stats), torch.cat(regimes)
    groups = {"overall": list(range(len(regimes)))}
    for loc in sorted(set(locations)):
        groups[f"location {loc}"] = [i for i, name in enumerate(locations) if name == loc]
    band = model.unstable_band()
    result = {"title": title, "scenes": len(regimes), "model": vars(model), "unstable_spacing_m": list(band),
              "groups": {}}
    for name, idx in groups.items():
        counts = Counter(regimes[idx].tolist())
        result["groups"][name] = {"scenes": len(idx), **{f"{r}_share": counts[i] / len(idx) for i, r in enumerate(REGIMES)},
                                  "mean_speed": float(stats[idx, 0].mean()), "mean_spacing": float(stats[idx, 3].mean())}
    lines = ["| group | scenes | free | synchronized | congested | mean speed (m/s) | mean spacing (m) |",
             "|---|---|---|---|---|---|---|"]
    for name, g in result["groups"].items():
        lines.append(f"| {name} | {g['scenes']} | {100 * g['free_share']:.2f} % | {100 * g['synchronized_share']:.2f} % "
                     f"| {100 * g['congested_share']:.2f} % | {g['mean_speed']:.1f} | {g['mean_spacing']:.1f} |")
    table = "\n".join(lines)
    print(f"unstable (synchronized) for spacings {band[0]:.1f}-{band[1]:.1f} m (V'(s) >= a/2, a = {model.a})")
    print(table)
    (out / "regime_report.json").write_text(json.dumps(result, indent=2))
    (out / "regime_report.md").write_text(f"# Regime report{': ' + title if title else ''}\n\n{table}\n")
    _scatter(stats.numpy(), regimes.numpy(), out / "regime_report.png", title)
    return result


def _scatter(stats: np.ndarray, regimes: np.ndarray, path: Path, title: str):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    density, speed = stats[:, STAT_NAMES.index("density")], stats[:, STAT_NAMES.index("mean_speed")]
    fig, ax = plt.subplots(figsize=(6, 4))
    for i, name in enumerate(REGIMES):
        sel = regimes == i
        ax.scatter(density[sel], speed[sel], s=4, alpha=0.4, c=COLOURS[name], label=f"{name} ({sel.sum()})")
    ax.set(xlabel="density (veh/km/lane)", ylabel="mean speed (m/s)", title=title or "flow regimes")
    ax.legend(markerscale=3)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
