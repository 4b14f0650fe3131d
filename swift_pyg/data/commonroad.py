"""The CommonRoad dataset: scenario XML files -> scenes with lanes, through the shared pipeline of
:class:`~swift_pyg.data.recording.TrackRecordingDataset`."""

from __future__ import annotations

from .commonroad_io import read_commonroad
from .recording import TrackRecordingDataset


class CommonRoad(TrackRecordingDataset):
    r"""CommonRoad scenarios (``*.xml``, 2020a layout) as scene graphs with lane centerlines.

    Each file is one recording (:func:`~swift_pyg.data.commonroad_io.read_commonroad`): its dynamic
    obstacles are cut into scenes by :func:`~swift_pyg.data.windows.cut_windows` (neighbours within
    ``config.neighbour_range`` along the road's mean heading), with the file's velocities, and every scene
    carries the file's lanelet centerlines as ``lane_pos`` / ``lane_mask`` (moved to the target's frame).
    Splits, caching and the report are those of :class:`~swift_pyg.data.recording.TrackRecordingDataset`
    (``report.json`` adds ``velocities_from_positions``: observed steps whose state had no velocity).

    Args: as :class:`~swift_pyg.data.recording.TrackRecordingDataset` (``raw_dir``: the folder of scenario files).
    """

    dataset_name = "commonroad"
    raw_suffixes = (".xml",)

    @staticmethod
    def read(path: str) -> list:
        return [read_commonroad(path)]
