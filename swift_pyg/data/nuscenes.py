"""nuScenes prediction scenes through the official ``nuscenes-devkit`` (extra ``nuscenes``).

The windows are the prediction challenge's (``get_prediction_challenge_split``: ``{instance}_{sample}``
tokens); each becomes one scene of the target and every vehicle annotated at that sample within
``config.neighbour_range`` metres, with 2 s of history and 6 s of future at 2 Hz read by ``PredictHelper``
(annotations placed on the 2 Hz grid by their sample timestamps, gaps masked), in the target's frame.
Lanes: where the map expansion is present (``maps/expansion/<location>.json``), the lanes and lane
connectors within ``config.neighbour_range`` of the target (``NuScenesMap.get_records_in_radius``),
discretized at 1 m, cut to that radius and resampled to ``LANE_POINTS`` points as ``lane_pos``; without
it, the map-free setting (no ``lane_pos``).
"""

from __future__ import annotations

import os.path as osp

import numpy as np

from .commonroad_io import LANE_POINTS, resample_polyline
from .recording import TrackRecordingDataset
from .scene import Scene
from .windows import WindowConfig, WindowReport, history_velocities

#: The prediction challenge's windows (:data:`swift_pyg.protocol.NUSCENES`), neighbours within 50 m.
NUSCENES_CONFIG = WindowConfig.of("nuscenes", neighbour_range=50.0)
SPLIT_NAMES = {
    "mini": {"train": "mini_train", "val": "mini_val", "test": "mini_val"},
    "full": {"train": "train", "val": "train_val", "test": "val"},
}


class NuScenes(TrackRecordingDataset):
    r"""nuScenes prediction-challenge windows as scene graphs (see the module docstring).

    Args:
        root: dataset folder (``processed/``).
        split: ``train`` / ``val`` / ``test``: the challenge's ``train`` / ``train_val`` / ``val`` splits
            (``mini_train`` / ``mini_val`` / ``mini_val`` for ``v1.0-mini``).
        raw_dir: the nuScenes ``dataroot`` (holding ``<version>/*.json`` and ``maps/prediction``).
        version: ``v1.0-trainval`` or ``v1.0-mini``.
        config: sampling (default 2 Hz, 2 s history, 6 s future, neighbours within 50 m).
    """

    dataset_name = "nuscenes"

    def __init__(
        self,
        root: str,
        split: str = "train",
        raw_dir: str | None = None,
        version: str = "v1.0-trainval",
        config: WindowConfig = NUSCENES_CONFIG,
        **kwargs,
    ):
        self.version = version
        super().__init__(root, split, raw_dir=raw_dir, config=config, **kwargs)

    @property
    def raw_file_names(self) -> list[str]:
        return [
            osp.join(self.version, "sample_annotation.json"),
            osp.join("maps", "prediction", "prediction_scenes.json"),
        ]

    def download(self):
        raise FileNotFoundError(
            f"NuScenes: {self.raw_dir} lacks {self.raw_file_names}: pass raw_dir= the nuScenes "
            "dataroot with the prediction challenge's maps/prediction/prediction_scenes.json"
        )

    def split_scenes(self):
        try:
            from nuscenes import NuScenes as Devkit
            from nuscenes.eval.prediction.splits import get_prediction_challenge_split
            from nuscenes.prediction import PredictHelper
        except ImportError as error:
            raise ImportError(
                "swift_pyg.data.NuScenes needs the nuScenes devkit: pip install 'swift_pyg[nuscenes]'"
            ) from error
        nusc = Devkit(self.version, self.raw_dir, verbose=False)
        helper = PredictHelper(nusc)
        self._maps = {}
        names = SPLIT_NAMES["mini" if "mini" in self.version else "full"]
        splits, report = {}, WindowReport(recordings=len(nusc.scene), vehicles=len(nusc.instance))
        for split, name in names.items():
            tokens = get_prediction_challenge_split(name, self.raw_dir)
            splits[split] = [self._scene(nusc, helper, token, report) for token in tokens]
        report.kept_windows = report.candidate_windows = sum(len(s) for s in splits.values())
        return splits, report, {}

    def _scene(self, nusc, helper, token: str, report: WindowReport) -> Scene:
        c = self.config
        instance, sample = token.split("_")
        target = helper.get_sample_annotation(instance, sample)
        agents = [
            a
            for a in helper.get_annotations_for_sample(sample)
            if a["category_name"].startswith("vehicle.")
            and a["instance_token"] != instance
            and np.hypot(*np.subtract(a["translation"][:2], target["translation"][:2])) <= c.neighbour_range
        ]
        agents = [target, *agents]
        h, t = c.hist_steps, c.fut_steps

        def stamp(token):  # microseconds
            return nusc.get("sample", token)["timestamp"]

        t0 = stamp(sample)
        x_pos, x_mask = np.zeros((len(agents), h + 1, 2)), np.zeros((len(agents), h + 1), bool)
        y, y_mask = np.zeros((len(agents), t, 2)), np.zeros((len(agents), t), bool)
        for n, agent in enumerate(agents):
            x_pos[n, -1], x_mask[n, -1] = agent["translation"][:2], True
            for past in helper.get_past_for_agent(agent["instance_token"], sample, c.hist_sec, False, False):
                k = h - int(round((t0 - stamp(past["sample_token"])) / 1e6 * c.hz))
                if 0 <= k < h:
                    x_pos[n, k], x_mask[n, k] = past["translation"][:2], True
            for future in helper.get_future_for_agent(agent["instance_token"], sample, c.fut_sec, False, False):
                k = int(round((stamp(future["sample_token"]) - t0) / 1e6 * c.hz)) - 1
                if 0 <= k < t:
                    y[n, k], y_mask[n, k] = future["translation"][:2], True
        velocity, unknown = history_velocities(x_pos, x_mask, 1.0 / c.hz)
        report.unknown_velocity_steps += int(unknown.sum())
        report.masked_history_steps += int((~x_mask).sum())
        report.masked_future_steps += int((~y_mask).sum())
        report.agents += len(agents)
        report.single_agent_scenes += len(agents) == 1
        scene_record = nusc.get("scene", nusc.get("sample", sample)["scene_token"])
        location = nusc.get("log", scene_record["log_token"])["location"]
        ids = np.array([nusc.getind("instance", a["instance_token"]) for a in agents])
        lanes = self._lanes(location, np.asarray(target["translation"][:2]))
        scene = Scene(
            x=np.concatenate((x_pos, velocity), -1),
            x_mask=x_mask,
            agent_ids=ids,
            target_mask=np.arange(len(agents)) == 0,
            y=y,
            y_mask=y_mask,
            dataset="nuscenes",
            location=location,
            scene_id=token,
            t0=t0 / 1e6,
            dt=1.0 / c.hz,
            lane_pos=lanes,
            lane_mask=None if lanes is None else np.ones(lanes.shape[:2], bool),
        )
        return scene.to_agent_frame(0)

    def _lanes(self, location: str, centre: np.ndarray) -> np.ndarray | None:
        """``[L, LANE_POINTS, 2]`` lane centerlines near ``centre`` (world frame), or None without the map."""
        if location not in self._maps:
            from nuscenes.map_expansion.map_api import NuScenesMap

            found = osp.exists(osp.join(self.raw_dir, "maps", "expansion", f"{location}.json"))
            self._maps[location] = NuScenesMap(self.raw_dir, location) if found else None
        nusc_map, radius = self._maps[location], self.config.neighbour_range
        if nusc_map is None:
            return None
        records = nusc_map.get_records_in_radius(*centre, radius, ["lane", "lane_connector"])
        lanes = []
        for points in nusc_map.discretize_lanes(records["lane"] + records["lane_connector"], 1.0).values():
            xy = np.asarray(points)[:, :2]
            xy = xy[np.linalg.norm(xy - centre, axis=1) <= radius]
            if len(xy) >= 2:
                lanes.append(resample_polyline(xy, LANE_POINTS))
        return np.stack(lanes) if lanes else np.zeros((0, LANE_POINTS, 2))  # same fields in every scene

    @property
    def processed_dir(self) -> str:
        return f"{super().processed_dir}-{self.version}"
