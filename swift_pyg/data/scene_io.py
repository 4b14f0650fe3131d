"""Scene files for ``swift-pyg predict`` / ``plot``: a JSON of :class:`Scene` fields, or a saved ``Data``.

JSON layout: the fields of :class:`Scene` as (nested) lists, world frame, e.g.
``{"x": [[[x, y, vx, vy], ...], ...], "x_mask": [[true, ...], ...], "agent_ids": [...],
"target_mask": [...], "dt": 0.2}``; ``y``/``y_mask`` and the lane fields are optional.
"""

from __future__ import annotations

import dataclasses
import json
from pathlib import Path

import numpy as np
import torch
from torch_geometric.data import Data
from torch_geometric.data.data import DataEdgeAttr, DataTensorAttr
from torch_geometric.data.storage import GlobalStorage

from .scene import Scene, SceneData, SceneError, scene_to_data

_ARRAYS = ("x", "x_mask", "agent_ids", "target_mask", "y", "y_mask", "lane_pos", "lane_mask", "lane_edges", "origin")
_INT = ("agent_ids", "lane_edges")
_BOOL = ("x_mask", "target_mask", "y_mask", "lane_mask")


def scene_to_json(scene: Scene, path: str | Path) -> None:
    """Write ``scene`` as the JSON of the module docstring."""
    fields = {f.name: getattr(scene, f.name) for f in dataclasses.fields(scene)}
    out = {
        k: (v.tolist() if isinstance(v, np.ndarray) else list(v) if isinstance(v, tuple) else v)
        for k, v in fields.items()
        if v is not None
    }
    Path(path).write_text(json.dumps(out))


def read_scene(path: str | Path) -> Scene:
    """The :class:`Scene` of a JSON scene file; errors name the file and the field."""
    path = Path(path)
    try:
        raw = json.loads(path.read_text())
    except (OSError, json.JSONDecodeError) as error:
        raise SceneError(f"{path}: not a readable JSON scene file ({error})") from error
    names = {f.name for f in dataclasses.fields(Scene)}
    unknown = sorted(set(raw) - names)
    if unknown:
        raise SceneError(f"{path}: unknown scene fields {unknown}; known: {sorted(names)}")
    missing = sorted({"x", "x_mask", "agent_ids", "target_mask"} - set(raw))
    if missing:
        raise SceneError(f"{path}: missing scene fields {missing}")
    kwargs = {}
    for key, value in raw.items():
        if key in _ARRAYS:
            kwargs[key] = np.asarray(value, dtype=bool if key in _BOOL else np.int64 if key in _INT else float)
        elif key == "feature_names":
            kwargs[key] = tuple(value)
        else:
            kwargs[key] = value
    try:
        return Scene(**kwargs)
    except (SceneError, ValueError, IndexError) as error:
        raise SceneError(f"{path}: {error}") from error


#: What a saved scene or a dataset's cache (``torch.save`` of ``Data``) may hold besides tensors: allowed for
#: weights-only loads, so that PyG's cache loading never falls back to running a file's pickle.
SAFE_SCENE_TYPES = [SceneData, Data, DataEdgeAttr, DataTensorAttr, GlobalStorage]
torch.serialization.add_safe_globals(SAFE_SCENE_TYPES)


def load_scene_data(path: str | Path) -> Data:
    """A scene file as the model's input: a JSON scene, moved to its first target's frame at t0 (``origin``,
    ``theta`` map predictions back to the world), or a ``Data`` saved with ``torch.save`` (``.pt``)."""
    path = Path(path)
    if not path.is_file():
        raise FileNotFoundError(f"scene file {str(path)!r} does not exist")
    if path.suffix == ".pt":
        try:  # weights only: a crafted file is refused before anything in it runs
            data = torch.load(path, weights_only=True)
        except Exception as error:  # noqa: BLE001 - a foreign, corrupt or unsafe file
            raise SceneError(f"{path}: not a scene this package loads (a torch.save of a Data; {error})") from None
        if not isinstance(data, Data):
            raise SceneError(f"{path}: holds a {type(data).__name__}, not a torch_geometric Data")
        return data
    return scene_to_data(read_scene(path).to_agent_frame())
