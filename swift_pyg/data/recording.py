"""The base of every dataset of recorded tracks: raw files in, scene graphs out, split, cached, reported."""

from __future__ import annotations

import hashlib
import json
import os
import os.path as osp
import shutil
import warnings
from dataclasses import asdict
from pathlib import Path

from torch_geometric.data import InMemoryDataset
from torch_geometric.transforms import Compose
from tqdm.auto import tqdm

from .scene import scene_to_data
from .splits import ALL, READ_SPLITS, SPLITS, keep_vehicles, split_by_vehicle, split_scored_agents
from .windows import WindowConfig, WindowReport, cut_windows

#: Version of the processed files: part of every cache key, raised whenever scenes, labels or E_op change.
PROCESSED_VERSION = 4


def file_fingerprint(path: str) -> tuple[int, str]:
    """A file's size and the hash of its content."""
    digest = hashlib.sha1()
    with open(path, "rb") as f:
        for block in iter(lambda: f.read(1 << 20), b""):
            digest.update(block)
    return os.path.getsize(path), digest.hexdigest()


def apply_transform(transform, data_list: list) -> list:
    """``transform`` on every scene, through ``apply_batched`` where a transform has it (e.g.
    SmallWorldGraph: many scenes at once), also inside a PyG ``Compose``."""
    if transform is None:
        return data_list
    if isinstance(transform, Compose):
        for inner in transform.transforms:
            data_list = apply_transform(inner, data_list)
        return data_list
    if hasattr(transform, "apply_batched"):
        return transform.apply_batched(data_list)
    return [transform(d) for d in data_list]


class TrackRecordingDataset(InMemoryDataset):
    r"""Recorded vehicle tracks as scene graphs: the pipeline every dataset of :mod:`swift_pyg.data` shares.

    Every raw file of the raw folder is read by :meth:`read` (a subclass's format) into recordings
    (:class:`~swift_pyg.data.tracks.Tracks`), resampled to ``config.hz`` and cut into scenes by
    :func:`cut_windows`: one scene per target vehicle and t0, holding every vehicle within
    ``config.neighbour_range`` along the road, in the target's frame at t0 (``data.origin``, ``data.theta``
    map predictions back), or with ``config.scenes="per_segment"`` one scene per road segment and t0 scoring
    every window in it. Windows are split 70/10/20 by target (scored) vehicle with ``seed``. Processing is cached
    in ``processed/<tag>/``, the tag changing with every setting, the pre-transform and pre-filter (their
    ``repr``), the content of every file processing reads (:meth:`fingerprint_paths`: its size and a hash of
    its content) and :data:`PROCESSED_VERSION`, and writes ``report.json`` (see :attr:`report`). A cache that
    cannot be read is rebuilt once, with a warning naming it; ``force_reload`` rebuilds it anyway.

    Args:
        root: folder holding ``raw/`` and ``processed/``.
        split: ``"train"``, ``"val"``, ``"test"``, or ``"all"`` (every window, for evaluating on another set).
        raw_dir: read the raw files from this folder instead of ``root/raw`` (e.g. a read-only copy).
        config: how scenes are cut (:class:`WindowConfig`).
        fractions, seed: the split by vehicle.
        train_fraction: train on this seeded fraction of the training split's vehicles only (:func:`keep_vehicles`:
            nested across fractions, the same every epoch); validation and test stay whole.
        transform, pre_transform, pre_filter, force_reload, log: as in PyG's ``InMemoryDataset``.

    Subclasses set ``dataset_name``, ``raw_suffixes`` and a static ``read(path) -> list[Tracks]`` (the
    recordings of one raw file), or override :meth:`split_scenes`.
    """

    dataset_name = "tracks"
    raw_suffixes: tuple = ()

    def __init__(
        self,
        root: str,
        split: str = "train",
        raw_dir: str | None = None,
        config: WindowConfig = WindowConfig(),
        fractions=(0.7, 0.1, 0.2),
        seed: int = 0,
        train_fraction: float = 1.0,
        transform=None,
        pre_transform=None,
        pre_filter=None,
        force_reload: bool = False,
        log: bool = True,
    ):
        if split not in READ_SPLITS:
            raise ValueError(f"split must be one of {READ_SPLITS}, got {split!r}")
        if not hasattr(self, "read") and type(self).split_scenes is TrackRecordingDataset.split_scenes:
            raise TypeError(f"{type(self).__name__}: a TrackRecordingDataset needs read(path) or split_scenes()")
        if not 0 < train_fraction <= 1:
            raise ValueError(f"train_fraction must lie in (0, 1], got {train_fraction}")
        self.split, self.config, self.fractions, self.seed = split, config, tuple(fractions), seed
        self.train_fraction = float(train_fraction)
        self._raw_dir = raw_dir
        super().__init__(root, transform, pre_transform, pre_filter, log=log, force_reload=force_reload)
        try:
            self._load_cache()
        except Exception as error:  # noqa: BLE001 - a truncated, foreign or corrupt cache file: rebuilt once
            message = f"the cache in {self.processed_dir} cannot be read ({type(error).__name__}: {error})"
            warnings.warn(f"{type(self).__name__}: {message}; rebuilding it", RuntimeWarning, stacklevel=2)
            shutil.rmtree(self.processed_dir)
            self._process()
            self._load_cache()

    def _load_cache(self) -> None:
        split = self.split
        if split == ALL:  # every window, in split order: a set to evaluate on as a whole
            windows = []
            for path in self.processed_paths[: len(SPLITS)]:
                self.load(path)
                self._data_list = None
                windows += [self.get(k) for k in range(len(self))]
            self.data, self.slices = self.collate(windows)
            self._data_list = None
        else:
            self.load(self.processed_paths[SPLITS.index(split)])
        self.report = json.loads(Path(self.processed_paths[-1]).read_text())

    @property
    def raw_dir(self) -> str:
        return self._raw_dir if self._raw_dir is not None else osp.join(self.root, "raw")

    @property
    def raw_file_names(self) -> list[str]:
        folder = Path(self.raw_dir)
        if not folder.is_dir():
            return []
        found = sorted(p for p in folder.iterdir() if p.suffix in self.raw_suffixes)
        folders = [str(p) for p in found if not p.is_file()]
        if folders:
            raise ValueError(
                f"{folders[0]}: a folder named like a raw file ({', '.join(self.raw_suffixes)}); move it away"
            )
        return [p.name for p in found]

    @property
    def processed_dir(self) -> str:
        settings = {
            "version": PROCESSED_VERSION,
            "config": asdict(self.config),
            "fractions": self.fractions,
            "seed": self.seed,
            "pre_transform": repr(self.pre_transform),
            "pre_filter": repr(self.pre_filter),
            "files": self._fingerprints(),
        }
        if self.train_fraction < 1:  # only then, so the caches of whole training splits keep their tags
            settings["train_fraction"] = self.train_fraction
        tag = hashlib.sha1(json.dumps(settings, sort_keys=True).encode()).hexdigest()[:10]
        return osp.join(self.root, "processed", tag)

    def _fingerprints(self) -> list:
        """The size and content hash of every file of :meth:`fingerprint_paths`, hashed once per dataset."""
        if getattr(self, "_files", None) is None:
            self._files = [(osp.relpath(p, self.raw_dir), *file_fingerprint(p)) for p in self.fingerprint_paths()]
        return self._files

    def fingerprint_paths(self) -> list[str]:
        """Every file processing reads, whose content keys the cache: the raw files; subclasses add what their
        reader takes beside them (maps, meta files)."""
        return [p for p in self.raw_paths if osp.isfile(p)]

    @property
    def processed_file_names(self) -> list[str]:
        return [f"{split}.pt" for split in SPLITS] + ["report.json"]

    def download(self):
        raise FileNotFoundError(
            f"{type(self).__name__}: no raw files ({', '.join(self.raw_suffixes)}) in "
            f"{self.raw_dir}; put the {self.dataset_name} files there or pass raw_dir="
        )

    def cut(self, recordings) -> tuple[list, list, WindowReport, dict]:
        """Scenes, target keys, report and per-recording counts of ``(tracks, targets)`` pairs (``targets``:
        the windows to cut, or None for all; see :func:`cut_windows`)."""
        scenes, keys, report, per_recording = [], [], WindowReport(), {}
        for tracks, targets in recordings:
            s, k, r = cut_windows(tracks, self.config, self.dataset_name, targets)
            scenes += s
            keys += k
            report += r
            per_recording[tracks.name] = {
                "vehicles": r.vehicles,
                "candidate_windows": r.candidate_windows,
                "kept_windows": r.kept_windows,
                "agents": r.agents,
            }
        return scenes, keys, report, per_recording

    def split_scenes(self) -> tuple[dict[str, list], WindowReport, dict]:
        """The scenes of each split, the report and per-recording counts (here: every raw file, split by
        target vehicle)."""
        recordings = (
            (t, None)
            for path in tqdm(self.raw_paths, desc=f"{type(self).__name__}: reading", disable=not self.log)
            for t in self.read(path)
        )
        scenes, keys, report, per_recording = self.cut(recordings)
        if self.config.per_segment:
            return split_scored_agents(scenes, keys, self.fractions, self.seed), report, per_recording
        splits = split_by_vehicle(keys, self.fractions, self.seed)
        return {name: [scenes[j] for j in idx] for name, idx in splits.items()}, report, per_recording

    def process(self):
        splits, report, per_recording = self.split_scenes()
        summary = report.to_dict()
        if self.train_fraction < 1:
            splits["train"], summary["train_fraction"] = keep_vehicles(splits["train"], self.train_fraction, self.seed)
        summary["per_recording"] = per_recording
        summary["windows_per_split"] = {name: len(scenes) for name, scenes in splits.items()}
        summary["scored_per_split"] = {name: int(sum(s.target_mask.sum() for s in v)) for name, v in splits.items()}
        for i, name in enumerate(SPLITS):
            data_list = [
                scene_to_data(scene)
                for scene in tqdm(splits[name], desc=f"{type(self).__name__}: {name}", disable=not self.log)
            ]
            if self.pre_filter is not None:
                kept = [d for d in data_list if self.pre_filter(d)]
                summary.setdefault("pre_filter_dropped", {})[name] = len(data_list) - len(kept)
                data_list = kept
            data_list = apply_transform(self.pre_transform, data_list)
            if not data_list:
                raise ValueError(
                    f"{type(self).__name__}: split {name!r} has no windows "
                    f"({report.summary()}); use more data or other fractions"
                )
            self.save(data_list, self.processed_paths[i])
        Path(self.processed_paths[-1]).write_text(json.dumps(summary, indent=2))
        if self.log:
            print(f"{type(self).__name__}: {report.summary()}; per split {summary['windows_per_split']}")

    def __repr__(self) -> str:
        return f"{type(self).__name__}({len(self)}, split={self.split!r})"
