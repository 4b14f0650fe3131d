"""The highD dataset: recordings (CSV triplets) -> scenes with lanes, through the shared pipeline of
:class:`~swift_pyg.data.recording.TrackRecordingDataset`."""

from __future__ import annotations

from .highd_io import read_highd
from .recording import TrackRecordingDataset
from .tracks import Tracks


class HighD(TrackRecordingDataset):
    r"""highD recordings as scene graphs, both driving directions, lane centre lines as ``lane_pos``.

    The raw folder holds the official ``XX_tracks.csv`` / ``XX_tracksMeta.csv`` / ``XX_recordingMeta.csv``
    (:func:`~swift_pyg.data.highd_io.read_highd`); 25 Hz resamples to ``config.hz`` (5 Hz: every fifth
    frame). Splits, caching and the report are those of :class:`~swift_pyg.data.recording.TrackRecordingDataset`.
    """

    dataset_name = "highd"
    raw_suffixes = (".csv",)

    @property
    def raw_file_names(self) -> list[str]:
        return [name for name in super().raw_file_names if name.endswith("_tracks.csv")]

    @staticmethod
    def read(path: str) -> list[Tracks]:
        return read_highd(path)
