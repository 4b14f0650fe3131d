"""Scenes, their PyG ``Data`` form, datasets, splits and transforms."""
from .frame import to_world
from .ngsim import NGSIM
from .ngsim_io import NGSIMFormatError, read_ngsim, write_ngsim_raw
from .scene import Scene, SceneError, scene_to_data
from .splits import split_by_vehicle
from .tracks import Tracks
from .windows import WindowConfig, WindowReport, cut_windows

__all__ = ["NGSIM", "NGSIMFormatError", "Scene", "SceneError", "Tracks", "WindowConfig", "WindowReport",
           "cut_windows", "read_ngsim", "scene_to_data", "split_by_vehicle", "to_world", "write_ngsim_raw"]
