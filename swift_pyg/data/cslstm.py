"""The CS-LSTM ``.mat`` splits as a dataset: the published windows, our scenes."""

from __future__ import annotations

import os.path as osp

from .mat_io import read_cslstm_mat
from .recording import TrackRecordingDataset
from .splits import SPLITS
from .windows import WindowReport

MAT_FILES = {"train": "TrainSet.mat", "val": "ValSet.mat", "test": "TestSet.mat"}


class CSLSTMMat(TrackRecordingDataset):
    r"""``TrainSet.mat`` / ``ValSet.mat`` / ``TestSet.mat`` of the CS-LSTM preprocessing as scene graphs.

    The splits are the files' own (not re-split by vehicle): each listed window (``traj``) becomes a scene
    at its frame, with the neighbourhood and velocities of :func:`~swift_pyg.data.windows.cut_windows`
    (the grid of neighbour ids is not used); windows off the ``config.hz`` grid or without the history
    and future the config asks for are dropped and counted in the report.

    Args:
        units: of the files' positions, ``"feet"`` (NGSIM) or ``"metres"`` (highD); hz: their frame rate.
        others: as :class:`~swift_pyg.data.recording.TrackRecordingDataset`.
    """

    dataset_name = "cslstm"
    raw_suffixes = (".mat",)

    def __init__(self, root: str, split: str = "train", units: str = "feet", hz: float = 10.0, **kwargs):
        self.units, self.source_hz = units, hz
        super().__init__(root, split, **kwargs)

    @property
    def raw_file_names(self) -> list[str]:
        return [MAT_FILES[s] for s in SPLITS]

    @property
    def processed_dir(self) -> str:
        return f"{super().processed_dir}-{self.units}-{self.source_hz:g}hz"

    def split_scenes(self):
        splits, report, per_recording = {}, WindowReport(), {}
        for name in SPLITS:
            scenes, _, r, counts = self.cut(
                read_cslstm_mat(osp.join(self.raw_dir, MAT_FILES[name]), self.units, self.source_hz)
            )
            splits[name] = scenes
            report += r
            per_recording.update(counts)
        return splits, report, per_recording
