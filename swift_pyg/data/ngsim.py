"""The NGSIM dataset: raw trajectory files (US-101, I-80, or the data portal's CSV) -> scene graphs."""

from __future__ import annotations

from .ngsim_io import read_ngsim
from .recording import TrackRecordingDataset


class NGSIM(TrackRecordingDataset):
    r"""NGSIM highway trajectories (US-101, I-80, or the data portal's CSV) as scene graphs.

    Every raw file (``.txt`` or ``.csv``, both layouts of :mod:`swift_pyg.data.ngsim_io`) is read, converted to
    metres and cut into scenes by the pipeline of :class:`~swift_pyg.data.recording.TrackRecordingDataset`
    (arguments, splits, cache and report are its own).
    """

    dataset_name = "ngsim"
    raw_suffixes = (".txt", ".csv")

    @staticmethod
    def read(path: str) -> list:
        return read_ngsim(path)
