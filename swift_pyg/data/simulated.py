"""Scenes from the built-in simulator: directly, or as a dataset that writes NGSIM raw files first."""

from __future__ import annotations

import hashlib
import json
import os.path as osp
from pathlib import Path

from tqdm.auto import tqdm

from ..sim import RECORD_HZ, SIMULATOR_VERSION, LaneDrop, OnRamp, Road, SimConfig, SimResult, simulate
from ..sim.calibration import load_driver_calibration
from ..sim.simulator import config_key
from ..sim.sumo import SumoConfig, run_sumo
from .ngsim_io import read_ngsim, write_ngsim_raw
from .recording import TrackRecordingDataset
from .tracks import Tracks, leader_spacing
from .windows import WindowConfig, cut_windows

#: Upstream and on-ramp demand (veh/h) of each regime's scenario.
REGIME_DEMAND = {"free": (1500.0, 300.0), "synchronized": (4000.0, 700.0), "congested": (4800.0, 900.0)}

#: Road layouts, the simulated "locations" (cross-location experiments): the bottlenecks of each regime's road.
#: ``mixed`` is the default traffic (an on-ramp everywhere, a lane drop under the congested demand); the others
#: put every regime's demand on one road: with the on-ramp, with a lane drop at 1.5 km and no ramp (the ramp's
#: demand enters upstream), or a plain road (the same). Which regimes a layout's traffic reaches is measured by
#: the regime labels, not assumed.
ROAD_LAYOUTS = {
    "mixed": {"free": ("ramp",), "synchronized": ("ramp",), "congested": ("ramp", "drop")},
    "on_ramp": dict.fromkeys(REGIME_DEMAND, ("ramp",)),
    "lane_drop": dict.fromkeys(REGIME_DEMAND, ("drop",)),
    "plain": dict.fromkeys(REGIME_DEMAND, ()),
}


def _layout(layout: str, regime: str) -> tuple[float, float, bool, bool]:
    """Upstream demand, ramp demand, whether the road has the ramp and whether it has the lane drop."""
    if layout not in ROAD_LAYOUTS:
        raise ValueError(f"unknown road layout {layout!r}; one of {sorted(ROAD_LAYOUTS)}")
    demand, ramp = REGIME_DEMAND[regime]
    parts = ROAD_LAYOUTS[layout][regime]
    has_ramp = "ramp" in parts
    return (demand if has_ramp else demand + ramp), ramp, has_ramp, "drop" in parts


def regime_scenarios(
    minutes: float = 5.0, seed: int = 0, layout: str = "mixed", drivers: str | None = None
) -> dict[str, SimConfig]:
    """The default traffic: one run per flow regime on a 2 km, 3-lane road (:data:`ROAD_LAYOUTS`).

    * ``free``: 1500 veh/h upstream, 300 veh/h on the ramp, far below capacity;
    * ``synchronized``: 4000 + 700 veh/h, near the capacity of the merge;
    * ``congested``: 4800 + 900 veh/h and, in the ``mixed`` layout, a lane drop at 1.5 km: a queue with
      stop-and-go waves.

    Without an on-ramp the ramp's demand enters upstream, so every layout carries the same flow.
    ``drivers`` (a driver calibration: a name of :data:`~swift_pyg.sim.calibration.DRIVER_CALIBRATIONS` or a
    ``swift-pyg calibrate`` file) gives the drivers, car-following model and lane-change threshold fitted to real
    data; ``None``: the uncalibrated drivers of :class:`~swift_pyg.sim.Drivers`.
    """
    fitted = None if drivers is None else load_driver_calibration(drivers)
    scenarios = {}
    for offset, regime in enumerate(REGIME_DEMAND):
        demand, ramp, has_ramp, has_drop = _layout(layout, regime)
        road = Road(on_ramp=OnRamp(demand=ramp) if has_ramp else None, lane_drop=LaneDrop(1500.0) if has_drop else None)
        config = SimConfig(road=road, demand=demand, minutes=minutes, seed=seed + offset)
        scenarios[regime] = config if fitted is None else fitted.apply(config)
    return scenarios


def sumo_regime_scenarios(minutes: float = 5.0, seed: int = 0, layout: str = "mixed") -> dict[str, SumoConfig]:
    """The traffic of :func:`regime_scenarios`, simulated by SUMO (:mod:`swift_pyg.sim.sumo`)."""
    scenarios = {}
    for offset, regime in enumerate(REGIME_DEMAND):
        demand, ramp, has_ramp, has_drop = _layout(layout, regime)
        scenarios[regime] = SumoConfig(
            demand=demand,
            ramp_demand=ramp if has_ramp else 0.0,
            lane_drop=1500.0 if has_drop else None,
            minutes=minutes,
            seed=seed + offset,
        )
    return scenarios


def simulation_tracks(result: SimResult, name: str = "sim") -> Tracks:
    """The recorded trajectories of a simulation as :class:`Tracks` (lateral x, longitudinal y)."""
    c = result.columns
    return Tracks(
        name=name,
        vehicle_id=c["Vehicle_ID"].astype("int64"),
        frame=c["Frame_ID"].astype("int64"),
        x=c["Local_X"],
        y=c["Local_Y"],
        lane=c["Lane_ID"].astype("int64"),
        hz=RECORD_HZ,
        spacing=leader_spacing(c["Space_Headway"], lambda row: f"simulation {name!r}, row {row}"),
    )


def simulation_scenes(result: SimResult, config: WindowConfig = WindowConfig(), name: str = "sim"):
    """Cut a simulation straight into scenes (no files): ``(scenes, target_keys, report)``."""
    return cut_windows(simulation_tracks(result, name), config, dataset="sim")


class SimulatedTraffic(TrackRecordingDataset):
    r"""Scenes from the built-in simulator, through the NGSIM reader and the shared pipeline.

    On first use, runs every scenario (default :func:`regime_scenarios`) and writes its trajectories as
    raw NGSIM files (``raw/<tag>/<scenario>.txt``, plus ``<scenario>.json`` with the run's summary); then
    processing, splits and caching are those of :class:`~swift_pyg.data.recording.TrackRecordingDataset`. The
    raw folder's tag covers the scenarios and :data:`~swift_pyg.sim.SIMULATOR_VERSION`, so a changed
    simulator never reuses old runs.

    Args:
        root: dataset folder.
        split: ``"train"``, ``"val"`` or ``"test"``.
        scenarios: name -> :class:`~swift_pyg.sim.SimConfig` (the built-in simulator) or
            :class:`~swift_pyg.sim.sumo.SumoConfig` (SUMO, extra ``sumo``); default :func:`regime_scenarios`.
        **kwargs: the remaining arguments of :class:`~swift_pyg.data.recording.TrackRecordingDataset`
            (``config``, ``fractions``, ``seed``, ...).
    """

    dataset_name = "sim"
    raw_suffixes = (".txt",)
    read = staticmethod(read_ngsim)

    def __init__(self, root: str, split: str = "train", scenarios: dict[str, SimConfig] | None = None, **kwargs):
        self.scenarios = regime_scenarios() if scenarios is None else scenarios
        runs = {k: [type(v).__name__, config_key(v)] for k, v in sorted(self.scenarios.items())}
        tag = hashlib.sha1(
            json.dumps({"simulator": SIMULATOR_VERSION, "runs": runs}, sort_keys=True).encode()
        ).hexdigest()[:10]
        super().__init__(root, split, raw_dir=osp.join(root, "raw", tag), **kwargs)

    @property
    def raw_file_names(self) -> list[str]:
        return [f"{name}.txt" for name in sorted(self.scenarios)]

    def download(self):
        Path(self.raw_dir).mkdir(parents=True, exist_ok=True)
        for name in tqdm(sorted(self.scenarios), desc="SimulatedTraffic: simulating", disable=not self.log):
            scenario = self.scenarios[name]
            result = run_sumo(scenario) if isinstance(scenario, SumoConfig) else simulate(scenario)
            # the summary first: the .txt (written whole or not at all) is what marks a scenario as simulated
            Path(self.raw_dir, f"{name}.json").write_text(json.dumps(result.summary, indent=2))
            write_ngsim_raw(osp.join(self.raw_dir, f"{name}.txt"), result.columns)
