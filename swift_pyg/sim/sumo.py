"""SUMO, the field's standard microscopic simulator, as a data source (extra ``sumo``: ``eclipse-sumo``).

:func:`run_sumo` writes a straight multi-lane highway (optionally an on-ramp and a lane drop) and its
demand from a :class:`SumoConfig`, builds the network with ``netconvert``, runs ``sumo`` headless with
floating-car-data output in CSV at 10 Hz, and returns the trajectories in NGSIM's columns (SI units) as
a :class:`~swift_pyg.sim.SimResult`, like the built-in simulator: ``SimulatedTraffic`` takes a
``SumoConfig`` scenario wherever it takes a ``SimConfig``. Arrivals are Poisson (``period="exp(rate)"``).
Frame of the output: Local_Y along the road (SUMO x), Local_X across it from the left edge (-SUMO y),
Lane_ID 1 the leftmost lane, ``lanes + 1`` the on-ramp.
"""

from __future__ import annotations

import csv
import os
import shutil
import subprocess
import tempfile
from dataclasses import asdict, dataclass
from pathlib import Path

import numpy as np

from .simulator import RECORD_HZ, SimResult


@dataclass(frozen=True)
class SumoConfig:
    """A SUMO scenario: road, demand (veh/h) and run length; ``sigma`` is the Krauss driver imperfection."""

    lanes: int = 3
    length: float = 2000.0
    demand: float = 3000.0
    lane_drop: float | None = None  # where one lane ends (m), or None
    ramp_demand: float = 0.0  # on-ramp inflow (veh/h); 0: no ramp
    ramp_at: float = 800.0  # where the ramp joins (m)
    minutes: float = 10.0
    warmup_minutes: float = 1.0  # simulated before recording starts
    speed_limit: float = 33.3
    sigma: float = 0.5
    seed: int = 0


def sumo_binary(name: str) -> str:
    """Path of a SUMO tool (``sumo``, ``netconvert``) from the ``eclipse-sumo`` package or the PATH."""
    try:
        import sumo

        path = Path(sumo.SUMO_HOME) / "bin" / name
        if path.is_file():
            return str(path)
    except ImportError:
        pass
    found = shutil.which(name)
    if found is None:
        raise FileNotFoundError(
            f"SUMO's {name!r} not found: pip install 'swift_pyg[sumo]' (eclipse-sumo) or put SUMO on the PATH"
        )
    return found


def _write_network(c: SumoConfig, folder: Path) -> None:
    nodes = [("start", 0.0, 0.0), ("end", c.length, 0.0)]
    cuts = sorted({p for p in (c.ramp_at if c.ramp_demand > 0 else None, c.lane_drop) if p is not None})
    if any(not 0 < p < c.length for p in cuts):
        raise ValueError(f"SumoConfig: ramp_at and lane_drop must lie inside the road (0, {c.length})")
    nodes[1:1] = [(f"n{i}", p, 0.0) for i, p in enumerate(cuts)]
    edges, lanes = [], c.lanes
    for i, ((a, xa, _), (b, _, _)) in enumerate(zip(nodes[:-1], nodes[1:], strict=True)):
        if c.lane_drop is not None and xa >= c.lane_drop:
            lanes = c.lanes - 1
        edges.append((f"e{i}", a, b, lanes))
    ramp = ""
    if c.ramp_demand > 0:
        join = next(name for name, x, _ in nodes if x == c.ramp_at)
        nodes.append(("ramp_start", max(0.0, c.ramp_at - 250.0), -40.0))
        ramp = f'  <edge id="ramp" from="ramp_start" to="{join}" numLanes="1" speed="{c.speed_limit * 0.7:.1f}"/>\n'
    (folder / "net.nod.xml").write_text(
        "<nodes>\n" + "".join(f'  <node id="{n}" x="{x:.2f}" y="{y:.2f}"/>\n' for n, x, y in nodes) + "</nodes>\n"
    )
    (folder / "net.edg.xml").write_text(
        "<edges>\n"
        + "".join(
            f'  <edge id="{e}" from="{a}" to="{b}" numLanes="{k}" speed="{c.speed_limit}"/>\n' for e, a, b, k in edges
        )
        + ramp
        + "</edges>\n"
    )
    route = " ".join(e for e, *_ in edges)
    end = (c.warmup_minutes + c.minutes) * 60
    flows = [
        f'  <flow id="main" type="car" route="main" begin="0" end="{end}" period="exp({c.demand / 3600:.6f})" '
        'departLane="best" departSpeed="max"/>\n'
    ]
    routes = [f'  <route id="main" edges="{route}"/>\n']
    if c.ramp_demand > 0:
        downstream = route[route.index(f"e{cuts.index(c.ramp_at) + 1}") :]
        routes.append(f'  <route id="ramp" edges="ramp {downstream}"/>\n')
        flows.append(
            f'  <flow id="ramp" type="car" route="ramp" begin="0" end="{end}" '
            f'period="exp({c.ramp_demand / 3600:.6f})" departLane="best" departSpeed="max"/>\n'
        )
    (folder / "demand.rou.xml").write_text(
        f'<routes>\n  <vType id="car" accel="2.6" decel="4.5" sigma="{c.sigma}" length="4.5" width="1.8" '
        f'maxSpeed="{c.speed_limit * 1.1:.1f}" speedDev="0.1"/>\n' + "".join(routes) + "".join(flows) + "</routes>\n"
    )


def _run(args: list[str], folder: Path) -> None:
    env = {**os.environ, "SUMO_HOME": str(Path(args[0]).parents[1])}
    done = subprocess.run(args, cwd=folder, env=env, capture_output=True, text=True)
    if done.returncode != 0:
        raise RuntimeError(f"{Path(args[0]).name} failed ({done.returncode}): {done.stderr.strip()[-2000:]}")


def _columns(fcd: Path, c: SumoConfig) -> dict[str, np.ndarray]:
    with open(fcd, newline="") as f:
        rows = list(csv.DictReader(f, delimiter=";"))
    start = c.warmup_minutes * 60
    rows = [r for r in rows if r.get("vehicle_id") and float(r["timestep_time"]) >= start - 1e-6]
    if not rows:
        raise RuntimeError(f"{fcd}: SUMO recorded no vehicle after the warm-up")
    names = {name: i + 1 for i, name in enumerate(dict.fromkeys(r["vehicle_id"] for r in rows))}
    time = np.array([float(r["timestep_time"]) for r in rows]) - start
    # SUMO numbers lanes from the right (lane_0); NGSIM from the left. Lanes keep their number past a drop.
    lane_id = np.array(
        [
            c.lanes + 1 if r["vehicle_lane"].startswith("ramp") else c.lanes - int(r["vehicle_lane"].rsplit("_", 1)[1])
            for r in rows
        ]
    )
    return {
        "Vehicle_ID": np.array([names[r["vehicle_id"]] for r in rows]),
        "Frame_ID": np.rint(time * RECORD_HZ).astype(np.int64) + 1,
        "Global_Time": time * 1000.0,
        "Local_X": -np.array([float(r["vehicle_y"]) for r in rows]),
        "Local_Y": np.array([float(r["vehicle_x"]) for r in rows]),
        "v_Vel": np.array([float(r["vehicle_speed"]) for r in rows]),
        "v_Length": np.full(len(rows), 4.5),
        "v_Width": np.full(len(rows), 1.8),
        "v_Class": np.full(len(rows), 2),
        "Lane_ID": lane_id,
    }


def run_sumo(config: SumoConfig, workdir: str | Path | None = None) -> SimResult:
    """Run one scenario (see the module docstring); ``workdir`` keeps the network, demand and FCD files."""
    with tempfile.TemporaryDirectory() as scratch:
        folder = Path(workdir or scratch)
        folder.mkdir(parents=True, exist_ok=True)
        _write_network(config, folder)
        _run(
            [
                sumo_binary("netconvert"),
                "--node-files",
                "net.nod.xml",
                "--edge-files",
                "net.edg.xml",
                "-o",
                "net.net.xml",
                "--offset.disable-normalization",
                "--no-warnings",
            ],
            folder,
        )
        end = (config.warmup_minutes + config.minutes) * 60
        _run(
            [
                sumo_binary("sumo"),
                "-n",
                "net.net.xml",
                "-r",
                "demand.rou.xml",
                "--begin",
                "0",
                "--end",
                f"{end}",
                "--step-length",
                f"{1 / RECORD_HZ}",
                "--fcd-output",
                "fcd.csv",
                "--no-step-log",
                "--no-warnings",
                "--seed",
                str(config.seed),
            ],
            folder,
        )
        columns = _columns(folder / "fcd.csv", config)
    ids = np.unique(columns["Vehicle_ID"])
    frames = np.unique(columns["Frame_ID"])
    summary = {
        "simulator": "sumo",
        "config": asdict(config),
        "vehicles_recorded": int(len(ids)),
        "vehicle_steps": int(len(columns["Frame_ID"])),
        "mean_speed": float(columns["v_Vel"].mean()),
        "mean_vehicles_on_road": float(len(columns["Frame_ID"]) / max(1, len(frames))),
    }
    return SimResult(columns, summary, config)
