"""highD recordings: the official CSV triplet ``XX_tracks.csv``, ``XX_tracksMeta.csv``, ``XX_recordingMeta.csv``.

highD gives each vehicle's bounding box by its upper-left corner (``x``, ``y``) and its size (``width``
along x, ``height`` across) in image-aligned metres with y pointing down, at ``frameRate`` (25 Hz). This
reader takes the box centre, flips y (and ``yVelocity``) so that the frame is right-handed, and splits a
recording by ``drivingDirection`` into two :class:`~swift_pyg.data.tracks.Tracks`: ``XX-upper``
(direction 1, driving towards -x) and ``XX-lower`` (direction 2, towards +x). Lanes: the centre lines
between consecutive lane markings of that side (``upperLaneMarkings`` / ``lowerLaneMarkings``, y of each
marking), straight polylines over the recording's x range.
"""

from __future__ import annotations

import csv
from pathlib import Path

import numpy as np

from .commonroad_io import LANE_POINTS
from .tracks import Tracks

TRACK_COLUMNS = ("frame", "id", "x", "y", "width", "height", "xVelocity", "yVelocity", "laneId")
META_COLUMNS = ("id", "drivingDirection")
RECORDING_COLUMNS = ("frameRate", "upperLaneMarkings", "lowerLaneMarkings")


class HighDFormatError(ValueError):
    """A file that is not valid highD data; the message names the file, the row and the column."""


def _read_csv(path: Path, required: tuple[str, ...]) -> dict[str, list[str]]:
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
        index = [header.index(c) for c in required]
        columns: dict[str, list[str]] = {c: [] for c in required}
        for line, row in enumerate(reader, start=2):
            if len(row) != len(header):
                raise HighDFormatError(f"{path}, row {line}: {len(row)} fields, the header has {len(header)}")
            for c, i in zip(required, index, strict=True):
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
    rows = _read_csv(tracks_path, TRACK_COLUMNS)
    meta = _read_csv(meta_path, META_COLUMNS)
    recording = _read_csv(recording_path, RECORDING_COLUMNS)
    if not rows["id"]:
        raise HighDFormatError(f"{tracks_path}: no rows")
    values = {c: _numbers(tracks_path, rows, c) for c in TRACK_COLUMNS}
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
        out.append(
            Tracks(
                f"{stem}-{side}",
                vid[keep],
                values["frame"][keep].astype(np.int64),
                x[keep],
                y[keep],
                values["laneId"][keep].astype(np.int64),
                hz,
                str(tracks_path),
                road_heading=heading,
                location=f"highD {stem}",
                vx=values["xVelocity"][keep],
                vy=-values["yVelocity"][keep],
                lanes=lanes,
            )
        )
    return out
