"""``swift-pyg simulate``: the built-in simulator's traffic written as NGSIM raw files, with a summary and a
space-time figure per run."""

from __future__ import annotations

import json
import time
from pathlib import Path

from ..data import write_ngsim_raw
from ..sim import Road, SimConfig, simulate
from ..sim.calibration import load_driver_calibration
from ..viz import plot_space_time


def simulate_to_ngsim(
    out: str | Path,
    demands=(3000.0,),
    minutes: float = 10.0,
    road: Road = Road(),
    car_following: str | None = None,
    drivers: str | None = None,
    seed: int = 0,
) -> list[Path]:
    """One simulation per upstream inflow of ``demands`` (veh/h) on ``road``, each written into ``out`` as
    ``sim-demand<d>-seed<s>.txt`` (NGSIM raw), ``.json`` (its summary) and ``.png`` (space-time speeds).
    ``drivers``: a driver calibration (name or file) whose fitted drivers replace the default ones;
    ``car_following``: ``idm`` or ``ovm`` (default: IDM, or the calibration's). Returns the ``.txt`` files."""
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    fitted = None if drivers is None else load_driver_calibration(drivers)
    written = []
    for demand in demands:
        config = SimConfig(road=road, demand=demand, minutes=minutes, car_following=car_following or "idm", seed=seed)
        if fitted is not None:
            config = fitted.apply(config, car_following)
        start = time.perf_counter()
        result = simulate(config, progress=True)
        name = out / f"sim-demand{demand:g}-seed{seed}"
        write_ngsim_raw(name.with_suffix(".txt"), result.columns)
        name.with_suffix(".json").write_text(json.dumps(result.summary, indent=2))
        plot_space_time(result.columns, name.with_suffix(".png"), title=f"{demand:g} veh/h, {config.car_following}")
        s = result.summary
        print(
            f"{name.with_suffix('.txt')}: {s['vehicles_recorded']} vehicles, {s['vehicle_steps']} vehicle-steps, "
            f"mean speed {s['mean_speed']:.1f} m/s, {s['still_queued']} still queued at the entrance "
            f"({time.perf_counter() - start:.1f} s)"
        )
        written.append(name.with_suffix(".txt"))
    return written
