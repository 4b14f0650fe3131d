"""Every dataset by the name configurations, ``prepare``, ``train``, ``evaluate`` and ``report`` use."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field

from .commonroad import CommonRoad
from .cslstm import CSLSTMMat
from .highd import HighD
from .interaction import Interaction
from .ngsim import NGSIM
from .nuscenes import NUSCENES_CONFIG, NuScenes
from .recording import TrackRecordingDataset
from .simulated import SimulatedTraffic, regime_scenarios, sumo_regime_scenarios


class DatasetRequestError(ValueError):
    """A request :func:`make_dataset` cannot serve: an unknown name, options the dataset does not take, no raw
    folder."""


@dataclass(frozen=True)
class DatasetKind:
    """How one dataset is built: its class, a line of help, whether it reads a folder of raw files, the keyword
    options it takes (``data.options`` of a configuration), its protocol (the configurations' default) and
    its default window fields besides the protocol's."""

    cls: type[TrackRecordingDataset]
    help: str
    needs_raw: bool = True
    options: tuple[str, ...] = ()
    protocol: str = "highway"
    window: dict = field(default_factory=dict)
    regime_ovm: str = "highway"  # the OVM that labels its regimes (swift_pyg.flow.OptimalVelocityModel.named)
    scenarios: Callable | None = None  # simulated sources: (minutes, seed) -> scenarios


#: The window of simulated traffic, where every vehicle is present: scenes of 100 m along the road (where E_op
#: is small-world-like in dense traffic), one per road segment and t0 with every window in it scored.
SIMULATED_WINDOW = {"neighbour_range": 100.0, "scenes": "per_segment"}

#: The window of the INTERACTION recordings: roundabouts and intersections have no road axis, so a scene is
#: every agent within 50 m of its target.
INTERACTION_WINDOW = {"neighbourhood": "radius", "neighbour_range": 50.0}

DATASETS: dict[str, DatasetKind] = {
    "ngsim": DatasetKind(NGSIM, "NGSIM trajectory .txt (US-101, I-80) or the data portal's .csv"),
    "commonroad": DatasetKind(CommonRoad, "CommonRoad scenario .xml, lanelets as the map"),
    "highd": DatasetKind(HighD, "highD XX_tracks.csv with its tracksMeta / recordingMeta, both directions"),
    "mat": DatasetKind(CSLSTMMat, "CS-LSTM TrainSet/ValSet/TestSet.mat, their own splits", options=("units", "hz")),
    "nuscenes": DatasetKind(
        NuScenes,
        "the nuScenes dataroot, prediction-challenge windows (extra nuscenes)",
        options=("version",),
        protocol="nuscenes",
        regime_ovm="helbing_tilch",
        window={"neighbour_range": NUSCENES_CONFIG.neighbour_range},
    ),
    "interaction": DatasetKind(
        Interaction,
        "INTERACTION recorded_trackfiles/<scenario>/vehicle_tracks_NNN.csv with maps/<scenario>.osm (Lanelet2)",
        protocol="interaction",
        window=INTERACTION_WINDOW,
    ),
    "sim": DatasetKind(
        SimulatedTraffic,
        "the built-in simulator's three regime scenarios",
        needs_raw=False,
        options=("minutes", "layout", "drivers"),
        window=SIMULATED_WINDOW,
        scenarios=regime_scenarios,
    ),
    "sumo": DatasetKind(
        SimulatedTraffic,
        "SUMO runs the three regime scenarios (extra sumo)",
        needs_raw=False,
        options=("minutes", "layout"),
        window=SIMULATED_WINDOW,
        scenarios=sumo_regime_scenarios,
    ),
}


def make_dataset(
    source: str, root: str, split: str, raw: str | None = None, options: dict | None = None, seed: int = 0, **kwargs
) -> TrackRecordingDataset:
    """The ``split`` of dataset ``source`` (a name of :data:`DATASETS`) in ``root``.

    Args:
        raw: the folder of raw files (datasets that read files).
        options: the dataset's own keyword options (:attr:`DatasetKind.options`; the simulators' ``minutes``
            per scenario and road ``layout`` (:data:`~swift_pyg.data.simulated.ROAD_LAYOUTS`), the built-in
            simulator's driver calibration ``drivers`` (:func:`~swift_pyg.data.simulated.regime_scenarios`), nuScenes'
            ``version``, the ``.mat`` files' ``units`` and ``hz``).
        seed: split seed (and the simulators' scenario seed).
        kwargs: the remaining arguments of :class:`~swift_pyg.data.recording.TrackRecordingDataset`
            (``config``, ``pre_transform``, ``log``, ...).
    """
    if source not in DATASETS:
        raise DatasetRequestError(f"unknown dataset {source!r}; one of {sorted(DATASETS)}")
    kind, options = DATASETS[source], dict(options or {})
    unknown = sorted(set(options) - set(kind.options))
    if unknown:
        raise DatasetRequestError(f"dataset {source!r} takes the options {list(kind.options)}, not {unknown}")
    if kind.scenarios is not None:
        return kind.cls(root, split, scenarios=kind.scenarios(**options, seed=seed), seed=seed, **kwargs)
    if not raw:
        raise DatasetRequestError(f"dataset {source!r} needs the folder of its raw files ({kind.help})")
    return kind.cls(root, split, raw_dir=raw, seed=seed, **options, **kwargs)
