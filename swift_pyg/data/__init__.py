"""Scenes, their PyG ``Data`` form, datasets, splits and transforms."""

from .commonroad import CommonRoad
from .commonroad_io import CommonRoadFormatError, read_commonroad
from .cslstm import CSLSTMMat
from .frame import to_world
from .highd import HighD
from .highd_io import HighDFormatError, read_highd
from .interaction import Interaction
from .interaction_io import InteractionFormatError, read_interaction_tracks, read_lanelet2_map
from .mat_io import MatFormatError, read_cslstm_mat
from .ngsim import NGSIM
from .ngsim_io import NGSIMFormatError, read_ngsim, write_ngsim_raw
from .nuscenes import NuScenes
from .recording import TrackRecordingDataset
from .registry import DATASETS, DatasetKind, make_dataset
from .scene import FOLLOW_BATCH, Scene, SceneError, scene_to_data
from .scene_io import load_scene_data, read_scene, scene_to_json
from .simulated import (
    ROAD_LAYOUTS,
    SimulatedTraffic,
    regime_scenarios,
    simulation_scenes,
    simulation_tracks,
    sumo_regime_scenarios,
)
from .splits import split_by_vehicle
from .tracks import Tracks
from .transforms import AgentFrame, NoisyHistory
from .windows import WindowConfig, WindowReport, cut_windows

__all__ = [
    "DATASETS",
    "FOLLOW_BATCH",
    "AgentFrame",
    "NoisyHistory",
    "CSLSTMMat",
    "CommonRoad",
    "CommonRoadFormatError",
    "DatasetKind",
    "HighD",
    "HighDFormatError",
    "Interaction",
    "InteractionFormatError",
    "MatFormatError",
    "NGSIM",
    "NGSIMFormatError",
    "NuScenes",
    "Scene",
    "SceneError",
    "SimulatedTraffic",
    "TrackRecordingDataset",
    "Tracks",
    "WindowConfig",
    "WindowReport",
    "cut_windows",
    "make_dataset",
    "load_scene_data",
    "read_commonroad",
    "read_cslstm_mat",
    "read_highd",
    "read_interaction_tracks",
    "read_lanelet2_map",
    "read_ngsim",
    "read_scene",
    "regime_scenarios",
    "ROAD_LAYOUTS",
    "scene_to_data",
    "scene_to_json",
    "simulation_scenes",
    "simulation_tracks",
    "split_by_vehicle",
    "sumo_regime_scenarios",
    "to_world",
    "write_ngsim_raw",
]
