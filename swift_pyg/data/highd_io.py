"""highD recordings: the official CSV triplet ``XX_tracks.csv``, ``XX_tracksMeta.csv``, ``XX_recordingMeta.csv``.

highD gives each vehicle's bounding box by its upper-left corner (``x``, ``y``) and its size (``width``
along x, ``height`` across) in image-aligned metres with y pointing down, at ``frameRate`` (25 Hz). This
reader takes the box centre, flips y (and ``yVelocity``) so that the frame is right-handed, and splits a
recording by ``drivingDirection`` into two :class:`~swift_pyg.data.tracks.Tracks`: ``XX-upper``
(direction 1, driving towards -x) and ``XX-lower`` (direction 2, towards +x). Lanes: the centre lines
between consecutive lane markings of that side (``upperLaneMarkings`` / ``lowerLaneMarkings``, y of each
marking), straight polylines over the recording's x range.

Spacing (:attr:`~swift_pyg.data.tracks.Tracks.spacing`, for the regime labels), where the file has
``precedingId`` (0: no preceding vehicle): the distance along the road between the box centres of a vehicle
and its preceding vehicle in the same frame, front to front for vehicles of equal length, the quantity NGSIM's
``Space_Headway`` records. The file's own ``dhw`` is not read, so that every dataset's spacing is that one
quantity whatever convention a headway column follows. A preceding id absent from its frame is counted in the
read report (``preceding vehicle not in the frame``) and leaves the row without a spacing.
"""

from __future__ import annotations

import csv
from pathlib import Path

import numpy as np

from .commonroad_io import LANE_POINTS
from .tracks import Tracks

TRACK_COLUMNS = ("frame", "id", "x", "y", "width", "height", "xVelocity", "yVelocity", "laneId")
#: Read where a tracks file has it: the id of each row's preceding vehicle (0: none), for the spacing.
PRECEDING_COLUMN = "precedingId"
META_COLUMNS = ("id", "drivingDirection")
RECORDING_COLUMNS = ("frameRate", "upperLaneMarkings", "lowerLaneMarkings")


class HighDFormatError(ValueError):
    """A file that is not valid highD data; the message names the file, the row and the column."""


def _read_csv(path: Path, required: tuple[str, ...], optional: tuple[str, ...] = ()) -> dict[str, list[str]]:
    """The ``required`` columns of a CSV file and those of ``optional`` it has, as strings."""
    if not path.is_file():
        raise HighDFormatError(
            f"{path}: missing (a highD recording is XX_tracks.csv, XX_tracksMeta.csv and "
            "XX_recordingMeta.csv side by side)"
        )
    with open(path, newline="") as f:
        reader = csv.reader(f)
        header = next(reader, None)
        if header is None:
            raise HighDFormatError(f"{path}: empty file")
        missing = [c for c in required if c not in header]
        if missing:
            raise HighDFormatError(f"{path}: missing columns {missing} (has {header})")
        read = required + tuple(c for c in optional if c in header)
        index = [header.index(c) for c in read]
        columns: dict[str, list[str]] = {c: [] for c in read}
        for line, row in enumerate(reader, start=2):
            if len(row) != len(header):
                raise HighDFormatError(f"{path}, row {line}: {len(row)} fields, the header has {len(header)}")
            for c, i in zip(read, index, strict=True):
                columns[c].append(row[i])
    return columns


def _numbers(path: Path, columns: dict, name: str) -> np.ndarray:
    try:
        values = np.asarray(columns[name], dtype=float)
    except ValueError:
        bad = next(i for i, v in enumerate(columns[name]) if not _is_number(v))
        raise HighDFormatError(
            f"{path}, row {bad + 2}, column {name!r}: {columns[name][bad]!r} is not a number"
        ) from None
    if not np.isfinite(values).all():
        bad = int(np.flatnonzero(~np.isfinite(values))[0])
        raise HighDFormatError(f"{path}, row {bad + 2}, column {name!r}: {values[bad]} is not finite")
    return values


def _is_number(text: str) -> bool:
    try:
        float(text)
        return True
    except ValueError:
        return False


def _markings(path: Path, text: str, name: str) -> np.ndarray:
    try:
        return np.asarray([float(v) for v in text.split(";") if v.strip()])
    except ValueError:
        raise HighDFormatError(f"{path}, column {name!r}: {text!r} is not a ';'-separated list of numbers") from None


def read_highd(tracks_path: str | Path, points: int = LANE_POINTS) -> list[Tracks]:
    """The two directions of one recording (give the path of its ``XX_tracks.csv``)."""
    tracks_path = Path(tracks_path)
    stem = tracks_path.name.removesuffix("_tracks.csv")
    meta_path, recording_path = (
        tracks_path.with_name(f"{stem}_{kind}.csv") for kind in ("tracksMeta", "recordingMeta")
    )
    rows = _read_csv(tracks_path, TRACK_COLUMNS, (PRECEDING_COLUMN,))
    meta = _read_csv(meta_path, META_COLUMNS)
    recording = _read_csv(recording_path, RECORDING_COLUMNS)
    if not rows["id"]:
        raise HighDFormatError(f"{tracks_path}: no rows")
    values = {c: _numbers(tracks_path, rows, c) for c in rows}
    direction_of = dict(
        zip(
            _numbers(meta_path, meta, "id").astype(int),
            _numbers(meta_path, meta, "drivingDirection").astype(int),
            strict=True,
        )
    )
    vid = values["id"].astype(np.int64)
    unknown = sorted(set(vid.tolist()) - set(direction_of))
    if unknown:
        raise HighDFormatError(
            f"{meta_path}: no drivingDirection for vehicle id(s) {unknown[:5]} of {tracks_path.name}"
        )
    hz = float(_numbers(recording_path, recording, "frameRate")[0])
    x = values["x"] + values["width"] / 2
    y = -(values["y"] + values["height"] / 2)
    direction = np.asarray([direction_of[v] for v in vid.tolist()])
    frame = values["frame"].astype(np.int64)
    spacing = absent = None
    if PRECEDING_COLUMN in values:
        spacing, absent = _preceding_spacing(vid, frame, x, values[PRECEDING_COLUMN].astype(np.int64))
    span = np.array([x.min(), x.max()])
    out = []
    for code, side, heading in ((1, "upper", np.pi), (2, "lower", 0.0)):
        keep = direction == code
        if not keep.any():
            continue
        marks = -_markings(recording_path, recording[f"{side}LaneMarkings"][0], f"{side}LaneMarkings")
        centres = (marks[1:] + marks[:-1]) / 2
        along = np.linspace(*(span[::-1] if code == 1 else span), points)
        lanes = np.stack([np.stack((along, np.full(points, c)), -1) for c in centres]) if len(centres) else None
        absent_here = 0 if absent is None else int(absent[keep].sum())
        out.append(
            Tracks(
                f"{stem}-{side}",
                vid[keep],
                frame[keep],
                x[keep],
                y[keep],
                values["laneId"][keep].astype(np.int64),
                hz,
                str(tracks_path),
                road_heading=heading,
                location=f"highD {stem}",
                vx=values["xVelocity"][keep],
                vy=-values["yVelocity"][keep],
                spacing=None if spacing is None else spacing[keep],
                lanes=lanes,
                read_report={"preceding vehicle not in the frame": absent_here} if absent_here else {},
            )
        )
    return out


def _preceding_spacing(vid: np.ndarray, frame: np.ndarray, x: np.ndarray, preceding: np.ndarray):
    """Each row's distance along the road (``|x|`` between box centres) to its ``preceding`` vehicle's row of
    the same frame, NaN where there is none (id 0) or that row is absent; and the rows whose one was absent."""
    key = vid * (int(frame.max()) + 1) + frame
    order = np.argsort(key)
    wanted = preceding * (int(frame.max()) + 1) + frame
    at = np.clip(np.searchsorted(key[order], wanted), 0, len(key) - 1)
    found = (preceding > 0) & (key[order][at] == wanted)
    spacing = np.where(found, np.abs(x[order][at] - x), np.nan)
    return spacing, (preceding > 0) & ~found
