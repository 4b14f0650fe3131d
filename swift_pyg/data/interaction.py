"""The INTERACTION dataset: drone recordings of merges, roundabouts and intersections, every agent present,
through the shared pipeline of :class:`~swift_pyg.data.recording.TrackRecordingDataset`."""

from __future__ import annotations

from pathlib import Path

from .interaction_io import read_interaction_tracks
from .recording import TrackRecordingDataset
from .tracks import Tracks


class Interaction(TrackRecordingDataset):
    r"""INTERACTION recordings as scene graphs, the Lanelet2 map's lanelet centerlines as ``lane_pos``.

    The raw folder is the dataset's own layout: ``recorded_trackfiles/<scenario>/vehicle_tracks_NNN.csv`` and
    ``maps/<scenario>.osm`` (:mod:`~swift_pyg.data.interaction_io`). Every track file is a recording (10 Hz,
    resampled to the protocol's rate); the scenes of roundabouts and intersections have no road axis, so the
    registry cuts them as discs around each target (``WindowConfig(neighbourhood="radius")``). Splits by
    track, caching and the report (with the rows and frames the reader left out or found missing) are those
    of :class:`~swift_pyg.data.recording.TrackRecordingDataset`.
    """

    dataset_name = "interaction"
    raw_suffixes = (".csv",)

    @property
    def raw_file_names(self) -> list[str]:
        folder = Path(self.raw_dir)
        return sorted(str(p.relative_to(folder)) for p in folder.glob("recorded_trackfiles/*/vehicle_tracks_*.csv"))

    def fingerprint_paths(self) -> list[str]:
        """The track files and the Lanelet2 maps they are read with."""
        return super().fingerprint_paths() + sorted(str(p) for p in Path(self.raw_dir).glob("maps/*.osm"))

    @staticmethod
    def read(path: str) -> list[Tracks]:
        return [read_interaction_tracks(path)]
