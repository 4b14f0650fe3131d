"""Regime OVMs fitted to car-following data, and the regime shares each one gives.

    python benchmarks/regime_ovm.py [--quick] [--raw DIR] [--out DIR]

Fits ``OptimalVelocityModel.fit`` to the car-following rows (Space_Headway > 0, with v_Vel and v_Acc) of
(a) the US-101 raw files (../shared/data/ngsim/us101 by default) and (b) the built-in simulator's default
traffic (IDM drivers, one run per regime; rows at the braking limit left out as censored). Writes each fit
as ``<out>/regime_ovm_<name>.json`` (the file a configuration's ``regimes.ovm`` reads) and prints, for the
training split of each dataset, the regime shares under the Helbing-Tilch, highway and fitted regime OVMs,
beside the paper's published NGSIM shares; a fit that is not physical (``OptimalVelocityModel.physical_problems``,
the sensitivity at its bound) is kept and its problems printed and written (``not_physical``). Writes
regime_ovm.json.
"""

from __future__ import annotations

import dataclasses
import json
import tempfile
import time
import warnings
from pathlib import Path

import numpy as np

from swift_pyg.data import NGSIM, SimulatedTraffic, regime_scenarios
from swift_pyg.data.ngsim_io import read_car_following
from swift_pyg.flow import OptimalVelocityModel
from swift_pyg.flow.report import PUBLISHED_SHARES, regime_report
from swift_pyg.sim.car_following import MAX_DECELERATION

from _common import ngsim_parser, table, write


def observations(files) -> dict[str, np.ndarray]:
    rows = [read_car_following(path) for path in files]
    out = {k: np.concatenate([r[k] for r in rows]) for k in ("spacing", "speed", "acceleration")}
    uncensored = out["acceleration"] > -MAX_DECELERATION + 1e-6
    return {k: v[uncensored] for k, v in out.items()}


def main():
    p = ngsim_parser(__doc__, root=None)
    args = p.parse_args()
    minutes = 1.0 if args.quick else 5.0
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    result, rows = {"datasets": {}}, []
    with tempfile.TemporaryDirectory() as tmp:
        sets = {
            "us101": (
                NGSIM(f"{tmp}/ngsim", "train", raw_dir=args.raw, log=False),
                sorted(Path(args.raw).glob("*.txt")),
            ),
        }
        sim = SimulatedTraffic(f"{tmp}/sim", "train", scenarios=regime_scenarios(minutes), log=False)
        sets["simulator"] = (sim, sorted(Path(sim.raw_dir).glob("*.txt")))
        for name, (dataset, files) in sets.items():
            obs = observations(files)
            start = time.perf_counter()
            with warnings.catch_warnings(record=True) as caught:  # a fit that is not physical is reported, as found
                warnings.simplefilter("always")
                fitted = OptimalVelocityModel.fit(obs["spacing"], obs["speed"], obs["acceleration"], strict=False)
            seconds = time.perf_counter() - start
            (out / f"regime_ovm_{name}.json").write_text(json.dumps(dataclasses.asdict(fitted), indent=2))
            problems = [str(w.message) for w in caught if "not physical" in str(w.message)]
            entry = {"observations": len(obs["spacing"]), "fit_seconds": seconds, "fitted": dataclasses.asdict(fitted),
                     "not_physical": problems, "scenes": len(dataset), "shares": {}}  # fmt: skip
            for problem in problems:
                print(f"{name}: {problem}")
            for label, model in (("helbing_tilch", OptimalVelocityModel()), ("highway", OptimalVelocityModel.highway()),
                                 ("fitted", fitted)):  # fmt: skip
                g = regime_report(dataset, model=model, progress=False).result["groups"]["overall"]
                shares = [100 * g[f"{r}_share"] for r in ("free", "synchronized", "congested")]
                entry["shares"][label] = {"percent": shares, "unstable_spacing_m": list(model.unstable_band()),
                                          "a": model.a, "free_speed": model.free_speed}  # fmt: skip
                band = model.unstable_band()
                rows.append({"dataset": name, "regime OVM": label, "a 1/s": f"{model.a:.3f}",
                             "free speed m/s": f"{model.free_speed:.1f}", "unstable m": f"{band[0]:.1f}-{band[1]:.1f}",
                             "free %": f"{shares[0]:.2f}", "sync %": f"{shares[1]:.2f}", "cong %": f"{shares[2]:.2f}",
                             "scenes": len(dataset)})  # fmt: skip
            result["datasets"][name] = entry
    published = PUBLISHED_SHARES["ngsim"]
    rows.append({"dataset": "NGSIM (published)", "regime OVM": "the paper's", "a 1/s": "", "free speed m/s": "",
                 "unstable m": "", "free %": f"{published[0]:.2f}", "sync %": f"{published[1]:.2f}",
                 "cong %": f"{published[2]:.2f}", "scenes": ""})  # fmt: skip
    result["published_ngsim_percent"] = list(published)
    text = table(rows, list(rows[0]))
    print(text)
    write(__file__, args.out, {**result, "quick": args.quick, "simulated_minutes": minutes})


if __name__ == "__main__":
    main()
