"""CommonRoad XML scenarios (2020a layout): dynamic obstacles as tracks, the lanelet network as the map.

Parsed with the standard library's ``xml.etree`` (the ``commonroad-io`` package pulls in shapely,
matplotlib styles and more to read the same two element types). Positions and velocities are in the
file's metres and m/s; the frame rate is ``1 / timeStepSize``. A state's ``velocity`` (along its
``orientation``) gives vx, vy; states without one get velocities from positions in the scenes, counted in
the dataset report. Lane centerlines are the midpoints of the left and right bounds, both resampled by
arc length to ``points`` points (fixed-length polylines for ``lane_pos``); the lanelets' successor and
adjacency relations (:func:`read_lanelets`) become ``lane_edges`` for the map encoder's lane graph.
"""

from __future__ import annotations

import gc
import math
import xml.etree.ElementTree as ET
from contextlib import contextmanager
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from .tracks import Tracks

LANE_POINTS = 20


class CommonRoadFormatError(ValueError):
    """A file that is not a usable CommonRoad scenario; the message names the file and the element."""


@dataclass
class Lanelet:
    """One lanelet: its bounds ``[P_i, 2]``, centerline ``[points, 2]`` and relations (lanelet ids)."""

    id: int
    left: np.ndarray
    right: np.ndarray
    centerline: np.ndarray
    successors: list[int] = field(default_factory=list)
    predecessors: list[int] = field(default_factory=list)
    adjacent_left: int | None = None
    adjacent_right: int | None = None


def resample_polyline(points: np.ndarray, count: int) -> np.ndarray:
    """``count`` points evenly spaced by arc length along a polyline ``[P, 2]`` (ends kept)."""
    step = np.linalg.norm(np.diff(points, axis=0), axis=1)
    arc = np.concatenate(([0.0], np.cumsum(step)))
    if arc[-1] == 0:
        return np.repeat(points[:1], count, 0)
    target = np.linspace(0.0, arc[-1], count)
    return np.stack([np.interp(target, arc, points[:, d]) for d in range(2)], -1)


def _fail(path, message: str):
    raise CommonRoadFormatError(f"{path}: {message}")


def _find(element, tag: str):
    """The element at a path of plain tags (``"position/point/x"``), through the first child of each tag in turn (a
    CommonRoad state holds one of each, so this is ``element.find(tag)``), without the path expression machinery,
    which costs most of a large file's reading."""
    for part in tag.split("/"):
        element = element.find(part)
        if element is None:
            return None
    return element


def _number(element, tag: str, path, where: str) -> float:
    node = _find(element, tag)
    if node is None or node.text is None:
        _fail(path, f"{where} has no <{tag.replace('/', '><')}>")
    try:
        value = float(node.text)
    except ValueError:
        _fail(path, f"{where}: <{tag}> is {node.text!r}, not a number")
    if not math.isfinite(value):
        _fail(path, f"{where}: <{tag}> is {value}")
    return value


def _integer(text, path, what: str) -> int:
    """An id or time step: a whole number, else an error naming the file and what it is."""
    try:
        value = float(text)
    except (TypeError, ValueError):
        _fail(path, f"{what} is {text!r}, not a whole number")
    if not value.is_integer():
        _fail(path, f"{what} is {text!r}, not a whole number")
    return int(value)


def _points(bound, path, where: str) -> np.ndarray:
    points = [(_number(p, "x", path, where), _number(p, "y", path, where)) for p in bound.findall("point")]
    if len(points) < 2:
        _fail(path, f"{where} has {len(points)} point(s); a bound needs at least 2")
    return np.asarray(points)


@contextmanager
def gc_paused():
    """Python's cyclic garbage collector paused: building a large tree (or list) of small objects, none in a cycle,
    otherwise sets off full collections over every object of the process, torch's included, again and again."""
    enabled = gc.isenabled()
    gc.disable()
    try:
        yield
    finally:
        if enabled:
            gc.enable()


def parse_xml(path, root_tag: str, error: type[ValueError]) -> ET.Element:
    """The root element of an XML file, which must be ``<root_tag>``; a corrupt, unreadable or other file raises
    ``error`` naming the file (and the line and column of a parse error)."""
    try:
        with gc_paused():
            root = ET.parse(path).getroot()
    except ET.ParseError as problem:
        line, column = problem.position
        raise error(
            f"{path}: not well-formed XML at line {line}, column {column} (truncated or corrupt file?)"
        ) from problem
    except OSError as problem:
        raise error(f"{path}: cannot be read ({problem})") from problem
    if root.tag != root_tag:
        raise error(f"{path}: root element is <{root.tag}>, not <{root_tag}>")
    return root


def _parse(path) -> ET.Element:
    return parse_xml(path, "commonRoad", CommonRoadFormatError)


def read_lanelets(root: ET.Element, path="", points: int = LANE_POINTS) -> list[Lanelet]:
    """The lanelet network of a parsed scenario."""
    lanelets = []
    for element in root.findall("lanelet"):
        where = f"lanelet {element.get('id')}"
        bounds = [element.find(side) for side in ("leftBound", "rightBound")]
        if any(b is None for b in bounds):
            _fail(path, f"{where} lacks its leftBound or rightBound")
        left, right = (_points(b, path, where) for b in bounds)
        centre = (resample_polyline(left, points) + resample_polyline(right, points)) / 2

        def refs(tag, element=element, where=where):
            return [_integer(e.get("ref"), path, f"{where}: <{tag}> ref") for e in element.findall(tag)]

        adjacent = {tag: (refs(tag) or [None])[0] for tag in ("adjacentLeft", "adjacentRight")}
        lanelets.append(
            Lanelet(
                _integer(element.get("id"), path, f"{where}: its id"),
                left,
                right,
                centre,
                refs("successor"),
                refs("predecessor"),
                adjacent["adjacentLeft"],
                adjacent["adjacentRight"],
            )
        )
    return lanelets


def _obstacle_states(root: ET.Element, path) -> list[tuple]:
    """``(id, time step, x, y, vx, vy, orientation)`` of every state of every dynamic obstacle."""
    rows = []
    for obstacle in root.findall("dynamicObstacle"):
        oid = _integer(obstacle.get("id"), path, f"dynamicObstacle id {obstacle.get('id')!r}: the id")
        states = [obstacle.find("initialState"), *obstacle.findall("trajectory/state")]
        if states[0] is None:
            _fail(path, f"dynamicObstacle {oid} has no initialState")
        seen = set()
        for state in states:
            where = f"dynamicObstacle {oid}, state"
            step = _integer(_number(state, "time/exact", path, where), path, f"{where}: <time><exact>")
            if step in seen:
                _fail(path, f"dynamicObstacle {oid} has two states at time step {step}")
            seen.add(step)
            where = f"dynamicObstacle {oid}, time step {step}"
            x, y = _number(state, "position/point/x", path, where), _number(state, "position/point/y", path, where)
            theta = _number(state, "orientation/exact", path, where)
            has_speed = _find(state, "velocity/exact") is not None
            speed = _number(state, "velocity/exact", path, where) if has_speed else math.nan
            rows.append((oid, step, x, y, speed * math.cos(theta), speed * math.sin(theta), theta))
    return rows


def read_commonroad(path: str | Path, points: int = LANE_POINTS) -> Tracks:
    """One scenario file as :class:`~swift_pyg.data.tracks.Tracks` with ``lanes`` (centerlines) and
    velocities; the road heading is the circular mean of the obstacles' orientations."""
    path = Path(path)
    with gc_paused():
        root = _parse(path)
        try:
            hz = 1.0 / float(root.get("timeStepSize"))
        except (TypeError, ValueError, ZeroDivisionError):
            _fail(path, f"<commonRoad> has no usable timeStepSize ({root.get('timeStepSize')!r})")
        rows = _obstacle_states(root, path)
    if not rows:
        _fail(path, "has no dynamicObstacle with states")
    vid, frame, x, y, vx, vy, theta = (np.asarray(c) for c in zip(*rows, strict=True))
    lanelets = read_lanelets(root, path, points)
    lanes = np.stack([lane.centerline for lane in lanelets]) if lanelets else None
    heading = float(np.arctan2(np.sin(theta).mean(), np.cos(theta).mean()))
    return Tracks(
        path.stem,
        vid.astype(np.int64),
        frame.astype(np.int64),
        x,
        y,
        np.zeros(len(vid), np.int64),
        hz,
        str(path),
        road_heading=heading,
        location=root.get("benchmarkID") or path.stem,
        vx=vx,
        vy=vy,
        lanes=lanes,
        lane_edges=lane_relations(lanelets) if lanelets else None,
    )


def lane_relations(lanelets: list[Lanelet]) -> np.ndarray:
    """``[2, E]`` edges between lanelets, by list position: j -> successor of j, predecessor -> j, and
    both ways between left/right neighbours (relations to lanelets not in the list are left out)."""
    index = {lane.id: i for i, lane in enumerate(lanelets)}
    pairs = set()
    for i, lane in enumerate(lanelets):
        pairs.update((i, index[s]) for s in lane.successors if s in index)
        pairs.update((index[p], i) for p in lane.predecessors if p in index)
        for side in (lane.adjacent_left, lane.adjacent_right):
            if side in index:
                pairs.update(((i, index[side]), (index[side], i)))
    return np.asarray(sorted(pairs), dtype=np.int64).reshape(-1, 2).T
