"""The INTERACTION dataset's files: ``recorded_trackfiles/<scenario>/vehicle_tracks_NNN.csv`` and the Lanelet2
map ``maps/<scenario>.osm``.

A track file has the columns ``track_id, frame_id, timestamp_ms, agent_type, x, y, vx, vy, psi_rad, length,
width`` (metres, m/s, radians; 10 Hz: ``timestamp_ms`` steps by 100). Rows are checked as they are read: a
missing column, a row with another number of fields, a value that is not a finite number, a time off the
10 Hz grid or out of step with ``frame_id``, a repeated (track, frame) and an unknown ``agent_type`` are errors
naming the file, the row and the field. Rows of road users that are not vehicles (``pedestrian/bicycle``) are
left out and counted, as are the frames missing inside a track (the pipeline masks them) and a scenario
without its map; the counts travel in :attr:`~swift_pyg.data.tracks.Tracks.read_report` into the dataset's
report.

The map is OSM XML written by Lanelet2: nodes in latitude / longitude around an origin (``0, 0`` for every
INTERACTION map), ways (line strings of nodes), and ``lanelet`` relations naming their ``left`` and ``right``
ways. Nodes are projected as the dataset's own tools and Lanelet2's ``UtmProjector`` do: UTM in the zone of
the origin, minus the origin's UTM position (:func:`utm_local`). Each lanelet's centerline is the mean of
its two bounds resampled by arc length; successors (a lanelet whose bounds start at the nodes where another's
end) and neighbours (lanelets sharing a bound) become ``lane_edges``. The plain XML reader is used instead of
the ``lanelet2`` package: it needs no compiled dependency, reads maps Lanelet2 rejects for inconsistent
tags, and gives the same centerlines (``tests/data/test_interaction.py`` compares both where ``lanelet2`` is
installed).
"""

from __future__ import annotations

import csv
import math
from pathlib import Path

import numpy as np

from .commonroad_io import LANE_POINTS, Lanelet, lane_relations, parse_xml, resample_polyline
from .tracks import Tracks

TRACK_COLUMNS = ("track_id", "frame_id", "timestamp_ms", "agent_type", "x", "y", "vx", "vy", "psi_rad", "length",
                 "width")  # fmt: skip
#: Agent types that are vehicles (kept) and road users that are not (their rows are left out and counted).
VEHICLE_TYPES = ("car", "truck", "bus", "motorcycle")
OTHER_ROAD_USERS = ("pedestrian/bicycle", "pedestrian", "bicycle")
HZ = 10.0
STEP_MS = 100
#: The origin (latitude, longitude) of every INTERACTION map.
MAP_ORIGIN = (0.0, 0.0)

_WGS84_A = 6378137.0
_WGS84_F = 1 / 298.257223563
_UTM_K0 = 0.9996


class InteractionFormatError(ValueError):
    """A file that is not valid INTERACTION data; the message names the file, the row or element and the field."""


def _utm(lat: np.ndarray, lon: np.ndarray, zone: int) -> tuple[np.ndarray, np.ndarray]:
    """UTM easting and northing (m) in ``zone`` of WGS84 latitudes and longitudes (degrees), by the
    transverse Mercator series of Snyder (1987, eqs. 8-9 to 8-13)."""
    e2 = _WGS84_F * (2 - _WGS84_F)
    ep2 = e2 / (1 - e2)
    phi, lam = np.radians(lat), np.radians(lon)
    lam0 = math.radians((zone - 1) * 6 - 180 + 3)
    n = _WGS84_A / np.sqrt(1 - e2 * np.sin(phi) ** 2)
    t, c = np.tan(phi) ** 2, ep2 * np.cos(phi) ** 2
    a = np.cos(phi) * (lam - lam0)
    m = _WGS84_A * (
        (1 - e2 / 4 - 3 * e2**2 / 64 - 5 * e2**3 / 256) * phi
        - (3 * e2 / 8 + 3 * e2**2 / 32 + 45 * e2**3 / 1024) * np.sin(2 * phi)
        + (15 * e2**2 / 256 + 45 * e2**3 / 1024) * np.sin(4 * phi)
        - (35 * e2**3 / 3072) * np.sin(6 * phi)
    )
    x = _UTM_K0 * n * (a + (1 - t + c) * a**3 / 6 + (5 - 18 * t + t**2 + 72 * c - 58 * ep2) * a**5 / 120)
    y = _UTM_K0 * (
        m
        + n
        * np.tan(phi)
        * (a**2 / 2 + (5 - t + 9 * c + 4 * c**2) * a**4 / 24 + (61 - 58 * t + t**2 + 600 * c - 330 * ep2) * a**6 / 720)
    )
    return x + 500000.0, y


def utm_local(lat, lon, origin: tuple[float, float] = MAP_ORIGIN) -> np.ndarray:
    """``[..., 2]`` metres of latitudes / longitudes (degrees) in the local frame of ``origin``: UTM in the
    origin's zone, minus the origin's UTM position (the INTERACTION tools' ``LL2XYProjector``)."""
    zone = math.floor((origin[1] + 180.0) / 6) + 1
    x, y = _utm(np.asarray(lat, float), np.asarray(lon, float), zone)
    x0, y0 = _utm(np.asarray(origin[0], float), np.asarray(origin[1], float), zone)
    return np.stack((x - x0, y - y0), -1)


def _fail(path, message: str):
    raise InteractionFormatError(f"{path}: {message}")


def _read_rows(path: Path) -> tuple[list[str], list[list[str]]]:
    try:
        with open(path, newline="") as f:
            rows = list(csv.reader(f))
    except (OSError, UnicodeDecodeError) as error:
        _fail(path, f"cannot be read ({error})")
    if not rows:
        _fail(path, "empty file (expected the header " + ",".join(TRACK_COLUMNS) + ")")
    header = [h.strip() for h in rows[0]]
    missing = [c for c in TRACK_COLUMNS if c not in header]
    if missing:
        _fail(path, f"missing columns {missing} (has {header})")
    unknown = [h for h in header if h not in TRACK_COLUMNS]
    if unknown:
        _fail(path, f"unknown columns {unknown}; a vehicle track file has {list(TRACK_COLUMNS)}")
    body = rows[1:]
    for line, row in enumerate(body, start=2):
        if len(row) != len(header):
            _fail(path, f"row {line}: {len(row)} fields, the header has {len(header)}")
    if not body:
        _fail(path, "has a header but no rows")
    return header, body


def _column(path, header, body, name: str, rows: np.ndarray) -> np.ndarray:
    i = header.index(name)
    try:
        values = np.asarray([body[r][i] for r in rows], dtype=float)
    except ValueError:
        for r in rows:
            try:
                float(body[r][i])
            except ValueError:
                _fail(path, f"row {r + 2}, column {name!r}: {body[r][i]!r} is not a number")
    bad = ~np.isfinite(values)
    if bad.any():
        r = rows[np.flatnonzero(bad)[0]]
        _fail(path, f"row {r + 2}, column {name!r}: {body[r][i]!r} is not a finite number")
    return values


def read_interaction_tracks(path: str | Path, map_path: str | Path | None = None, points: int = LANE_POINTS) -> Tracks:
    """One track file as :class:`~swift_pyg.data.tracks.Tracks` (10 Hz, the file's x / y metres, its
    velocities), with the lanes of ``map_path`` (default: ``maps/<scenario>.osm`` beside
    ``recorded_trackfiles``); see the module docstring for what is checked and counted."""
    path = Path(path)
    header, body = _read_rows(path)
    kind = np.asarray([row[header.index("agent_type")].strip() for row in body])
    unknown = sorted(set(kind.tolist()) - set(VEHICLE_TYPES) - set(OTHER_ROAD_USERS))  # str, not np.str_
    if unknown:
        line = int(np.flatnonzero(kind == unknown[0])[0]) + 2
        _fail(path, f"row {line}, column 'agent_type': unknown agent type {unknown[0]!r}; known: "
                    f"{list(VEHICLE_TYPES)} (vehicles) and {list(OTHER_ROAD_USERS)} (left out)")  # fmt: skip
    report = {}
    vehicle = np.isin(kind, VEHICLE_TYPES)
    for other in OTHER_ROAD_USERS:
        if (kind == other).any():
            report[f"rows of {other} (not vehicles), left out"] = int((kind == other).sum())
    rows = np.flatnonzero(vehicle)
    if not len(rows):
        _fail(path, "has no vehicle rows (agent types " + ", ".join(sorted(set(kind))) + ")")
    values = {name: _column(path, header, body, name, rows) for name in TRACK_COLUMNS if name != "agent_type"}
    track, frame_id, stamp = (values[k] for k in ("track_id", "frame_id", "timestamp_ms"))
    for name, v in (("track_id", track), ("frame_id", frame_id)):
        off = np.flatnonzero(v != np.round(v))
        if len(off):
            _fail(path, f"row {rows[off[0]] + 2}, column {name!r}: {v[off[0]]:g} is not a whole number")
    frame = np.round(stamp / STEP_MS).astype(np.int64)
    off_grid = np.flatnonzero(np.abs(stamp - frame * STEP_MS) > 1.0)
    if len(off_grid):
        _fail(path, f"row {rows[off_grid[0]] + 2}, column 'timestamp_ms': {stamp[off_grid[0]]:g} ms is off the "
                    f"{HZ:g} Hz grid (steps of {STEP_MS} ms)")  # fmt: skip
    offset = frame - frame_id.astype(np.int64)
    out_of_step = np.flatnonzero(offset != offset[0])
    if len(out_of_step):
        r = rows[out_of_step[0]]
        _fail(path, f"row {r + 2}: frame_id {frame_id[out_of_step[0]]:g} and timestamp_ms {stamp[out_of_step[0]]:g} "
                    f"are out of step with the first row's")  # fmt: skip
    track = track.astype(np.int64)
    order = np.lexsort((frame, track))
    repeated = np.flatnonzero((np.diff(track[order]) == 0) & (np.diff(frame[order]) == 0))
    if len(repeated):
        r = rows[order[repeated[0] + 1]]
        _fail(path, f"row {r + 2}: track {track[order[repeated[0]]]} has frame {frame_id[order[repeated[0]]]:g} twice")
    starts = np.flatnonzero(np.r_[True, np.diff(track[order]) != 0])  # each track's first row, in order
    span = np.maximum.reduceat(frame[order], starts) - np.minimum.reduceat(frame[order], starts) + 1
    missing = int(span.sum() - len(track))
    if missing:
        report["frames missing inside tracks (masked)"] = missing
    scenario = path.parent.name
    if map_path is None:
        map_path = path.parents[2] / "maps" / f"{scenario}.osm" if len(path.parents) > 2 else None
    lanes = edges = None
    if map_path is not None and Path(map_path).is_file():
        lanes, edges = read_lanelet2_map(map_path, points=points)
    else:
        report["recordings without a map"] = 1
    psi = values["psi_rad"]
    return Tracks(
        f"{scenario}/{path.stem}",
        track,
        frame,
        values["x"],
        values["y"],
        np.zeros(len(track), np.int64),
        HZ,
        str(path),
        line=rows + 2,
        road_heading=float(np.arctan2(np.sin(psi).mean(), np.cos(psi).mean())),
        location=scenario,
        vx=values["vx"],
        vy=values["vy"],
        lanes=lanes,
        lane_edges=edges,
        read_report=report,
    )


def read_lanelet2_map(
    path: str | Path, origin: tuple[float, float] = MAP_ORIGIN, points: int = LANE_POINTS
) -> tuple[np.ndarray | None, np.ndarray | None]:
    """The lanelets of a Lanelet2 OSM map: centerlines ``[L, points, 2]`` (metres in the frame of ``origin``)
    and ``lane_edges [2, E]`` (successors and neighbours), or ``(None, None)`` for a map without lanelets."""
    root = parse_xml(path, "osm", InteractionFormatError)
    ids, coords = [], []
    for node in root.findall("node"):
        try:
            ids.append(int(node.get("id")))
            coords.append((float(node.get("lat")), float(node.get("lon"))))
        except (TypeError, ValueError):
            _fail(path, f"node {node.get('id')!r}: needs a whole id and numeric lat and lon attributes")
    if not np.isfinite(np.asarray(coords, float)).all():
        _fail(path, "a node's lat or lon is not a finite number")
    xy = utm_local(*np.asarray(coords, float).reshape(-1, 2).T, origin=origin) if coords else np.zeros((0, 2))
    node_xy = dict(zip(ids, xy))
    ways = {}
    for way in root.findall("way"):
        refs = [int(nd.get("ref")) for nd in way.findall("nd")]
        missing = [r for r in refs if r not in node_xy]
        if missing:
            _fail(path, f"way {way.get('id')}: refers to missing node(s) {missing[:5]}")
        ways[int(way.get("id"))] = refs
    lanelets, bounds = [], []
    for relation in root.findall("relation"):
        tags = {t.get("k"): t.get("v") for t in relation.findall("tag")}
        if tags.get("type") != "lanelet":
            continue
        rid = int(relation.get("id"))
        side = {m.get("role"): int(m.get("ref")) for m in relation.findall("member") if m.get("type") == "way"}
        for role in ("left", "right"):
            if role not in side:
                _fail(path, f"lanelet relation {rid}: no member way with role {role!r}")
            if side[role] not in ways or len(ways[side[role]]) < 2:
                _fail(path, f"lanelet relation {rid}: its {role} way {side[role]} is missing or has < 2 nodes")
        left, right = list(ways[side["left"]]), list(ways[side["right"]])
        r0, l0, l1 = node_xy[right[0]], node_xy[left[0]], node_xy[left[-1]]
        if np.linalg.norm(r0 - l1) < np.linalg.norm(r0 - l0):  # drawn in opposite directions: as Lanelet2 does,
            left = left[::-1]  # the right bound gives the lanelet's direction
        left_xy, right_xy = np.stack([node_xy[n] for n in left]), np.stack([node_xy[n] for n in right])
        centre = (resample_polyline(left_xy, points) + resample_polyline(right_xy, points)) / 2
        lanelets.append(Lanelet(rid, left_xy, right_xy, centre))
        bounds.append((side["left"], side["right"], (left[0], right[0]), (left[-1], right[-1])))
    if not lanelets:
        return None, None
    starts = {}
    for lane, (_, _, start, _) in zip(lanelets, bounds):
        starts.setdefault(start, []).append(lane.id)
    by_right = {}
    for lane, (_, right_way, _, _) in zip(lanelets, bounds):
        by_right.setdefault(right_way, []).append(lane.id)
    for lane, (left_way, _, _, end) in zip(lanelets, bounds):
        lane.successors = [s for s in starts.get(end, []) if s != lane.id]
        lane.adjacent_left = next((n for n in by_right.get(left_way, []) if n != lane.id), None)
    return np.stack([lane.centerline for lane in lanelets]), lane_relations(lanelets)
