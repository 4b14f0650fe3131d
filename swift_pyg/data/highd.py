"""The highD dataset: recordings (CSV triplets) -> scenes with lanes, through the shared pipeline of
:class:`~swift_pyg.data.recording.TrackRecordingDataset`."""

from __future__ import annotations

from pathlib import Path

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

    def fingerprint_paths(self) -> list[str]:
        """The track files and the meta files of their recordings."""
        folder = Path(self.raw_dir)
        meta = [folder / n.replace("_tracks.csv", f"_{kind}.csv") for n in self.raw_file_names
                for kind in ("tracksMeta", "recordingMeta")]  # fmt: skip
        return super().fingerprint_paths() + [str(p) for p in meta if p.is_file()]

    @staticmethod
    def read(path: str) -> list[Tracks]:
        return read_highd(path)
