"""Cutting scenes (windows) out of a recording's tracks, for all targets and t0 at once.

A window is a vehicle at a t0 on a stride grid where it has ``hist_sec`` of history and at least
``min_future_sec`` of future. With ``scenes="per_target"`` each window is a scene of its own, holding every
vehicle present at t0 within ``neighbour_range`` metres along the road of the target (across all lanes), the
target scored. With ``scenes="per_segment"`` the road is cut into segments of ``neighbour_range`` metres and
each segment and t0 is one scene, centred on the window nearest the segment's middle, holding every vehicle
within ``neighbour_range`` of it, every window of the segment scored: the same scored windows in about
``window agents / 2`` times fewer scenes. Steps where a vehicle is not observed are masked; each reason a
candidate window is dropped is counted in a :class:`WindowReport`.
"""

from __future__ import annotations

import math
from collections import Counter
from dataclasses import dataclass, field, fields

import numpy as np

from ..flow.statistics import LANE_WIDTH
from ..protocol import HIGHWAY, Protocol, get_protocol
from .frame import heading_at_t0, move_scene_arrays, move_to_frame
from .scene import Scene
from .tracks import Tracks

NGSIM_NEIGHBOUR_RANGE = 90 * 0.3048  # the classic +-90 ft NGSIM neighbourhood, in metres
#: How windows become scenes (see the module's docstring).
SCENE_MODES = ("per_target", "per_segment")
#: What a scene's neighbourhood is: a stretch of road (``neighbour_range`` along the road's heading, every lane)
#: or a disc (``neighbour_range`` around the target, for scenes without a longitudinal axis: roundabouts,
#: intersections).
NEIGHBOURHOODS = ("road", "radius")


@dataclass(frozen=True)
class WindowConfig:
    """How scenes are cut. Defaults: the highway protocol (:data:`swift_pyg.protocol.HIGHWAY`); for another
    protocol, :meth:`of`.

    Args:
        hz: sampling rate of the scenes (tracks are resampled to it).
        hist_sec: history before t0 (the scene has ``hist_sec * hz + 1`` history steps, t0 included).
        fut_sec: prediction horizon (``fut_sec * hz`` future steps).
        min_future_sec: the target's track must reach this far past t0; later steps are masked.
            ``None`` means the full ``fut_sec``.
        stride_sec: spacing of t0 on the recording's time grid (0.2 s at 5 Hz = every frame).
        neighbour_range: longitudinal half-width of the neighbourhood (m): the scene's extent along the road.
            The classic NGSIM +-90 ft holds 2-9 agents, too few for a small world; about 100 m holds 20-30
            in dense traffic (``swift-pyg report graphs`` shows the difference).
        lateral_range: half-width across the road (m) from the target; ``None``: every lane.
        max_agents: keep the target and its nearest others up to this many agents (``None``: all); the agents
            left out are counted in the report, and the density still counts every agent of the window.
        scenes: ``"per_target"`` (a scene per window, its target scored) or ``"per_segment"`` (a scene per road
            segment of ``neighbour_range`` and t0, every window in it scored; needs every lane and every agent,
            so no ``lateral_range`` or ``max_agents``).
        neighbourhood: ``"road"`` (``neighbour_range`` along the road) or ``"radius"`` (within
            ``neighbour_range`` of the target, :data:`NEIGHBOURHOODS`; one scene per target).
    """

    hz: float = HIGHWAY.hz
    hist_sec: float = HIGHWAY.hist_sec
    fut_sec: float = HIGHWAY.fut_sec
    min_future_sec: float | None = None
    stride_sec: float = 1.0
    neighbour_range: float = NGSIM_NEIGHBOUR_RANGE
    lateral_range: float | None = None
    max_agents: int | None = None
    scenes: str = "per_target"
    neighbourhood: str = "road"

    def __post_init__(self):
        for name in ("hz", "fut_sec", "stride_sec", "neighbour_range", "lateral_range", "min_future_sec"):
            value = getattr(self, name)
            if value is not None and not (isinstance(value, (int, float)) and math.isfinite(value) and value > 0):
                raise ValueError(f"WindowConfig.{name} must be a positive number, got {value!r}")
        if not (isinstance(self.hist_sec, (int, float)) and math.isfinite(self.hist_sec) and self.hist_sec >= 0):
            raise ValueError(f"WindowConfig.hist_sec must be a number >= 0, got {self.hist_sec!r}")
        if self.max_agents is not None and not (isinstance(self.max_agents, int) and self.max_agents >= 1):
            raise ValueError(f"WindowConfig.max_agents must be a whole number >= 1 or None, got {self.max_agents!r}")
        for name in ("hist_sec", "fut_sec", "min_future_sec"):
            if getattr(self, name) is not None:
                self.steps(getattr(self, name), f"WindowConfig.{name}=")
        if self.min_future_sec is not None and self.min_future_sec > self.fut_sec:
            raise ValueError(f"WindowConfig.min_future_sec must lie in (0, fut_sec], got {self.min_future_sec}")
        if self.scenes not in SCENE_MODES:
            raise ValueError(f"scenes must be one of {SCENE_MODES}, got {self.scenes!r}")
        if self.neighbourhood not in NEIGHBOURHOODS:
            raise ValueError(f"neighbourhood must be one of {NEIGHBOURHOODS}, got {self.neighbourhood!r}")
        if self.per_segment and self.neighbourhood == "radius":
            raise ValueError("scenes='per_segment' cuts the road into segments; neighbourhood='radius' has no road")
        if self.per_segment and (self.lateral_range is not None or self.max_agents is not None):
            raise ValueError(
                "scenes='per_segment' scores every window of a segment, so it needs every lane and every agent: "
                f"lateral_range and max_agents must be None, got {self.lateral_range} and {self.max_agents}"
            )

    @property
    def per_segment(self) -> bool:
        return self.scenes == "per_segment"

    @classmethod
    def of(cls, protocol: str | Protocol, **cutting) -> WindowConfig:
        """The windows of a protocol (its rate, history and future), with the other fields ``cutting``."""
        p = get_protocol(protocol)
        return cls(hz=p.hz, hist_sec=p.hist_sec, fut_sec=p.fut_sec, **cutting)

    def steps(self, seconds: float, what: str = "") -> int:
        """``seconds`` in steps of ``1 / hz``; a duration off the grid is an error (``what`` names it)."""
        value = seconds * self.hz
        if abs(value - round(value)) > 1e-6:
            raise ValueError(f"{what}{seconds} s is not a whole number of steps at {self.hz} Hz")
        return int(round(value))

    @property
    def hist_steps(self) -> int:
        return self.steps(self.hist_sec)

    @property
    def fut_steps(self) -> int:
        return self.steps(self.fut_sec)

    @property
    def min_future_steps(self) -> int:
        # construction checked that min_future_sec lies in (0, fut_sec] on the step grid
        return self.fut_steps if self.min_future_sec is None else self.steps(self.min_future_sec)

    @property
    def stride(self) -> int:
        return max(1, self.steps(self.stride_sec))


@dataclass
class WindowReport:
    """What window cutting kept and dropped, and how much it masked."""

    recordings: int = 0
    rows: int = 0
    rows_resampled: int = 0
    vehicles: int = 0
    candidate_windows: int = 0
    kept_windows: int = 0
    dropped: Counter = field(default_factory=Counter)
    read: Counter = field(default_factory=Counter)  # what the readers left out or found (Tracks.read_report)
    masked_history_steps: int = 0
    masked_future_steps: int = 0
    single_agent_scenes: int = 0
    unknown_velocity_steps: int = 0
    velocities_from_positions: int = 0  # observed steps whose source gave no velocity (differences used)
    agents: int = 0
    agents_beyond_cap: int = 0  # in the window but left out by max_agents
    scenes: int = 0  # the kept windows' scenes (fewer than the windows per segment)

    def __iadd__(self, other: WindowReport):
        for f in fields(self):
            setattr(self, f.name, getattr(self, f.name) + getattr(other, f.name))
        return self

    def to_dict(self) -> dict:
        return {
            f.name: dict(getattr(self, f.name)) if f.name in ("dropped", "read") else getattr(self, f.name)
            for f in fields(self)
        }

    def summary(self) -> str:
        drops = ", ".join(f"{n} {reason}" for reason, n in sorted(self.dropped.items())) or "none"
        read = (
            "; reading: " + ", ".join(f"{n} {reason}" for reason, n in sorted(self.read.items())) if self.read else ""
        )
        return " ".join(
            (
                f"{self.recordings} recording(s), {self.rows} rows ({self.rows_resampled} after resampling),",
                f"{self.vehicles} vehicles: kept {self.kept_windows} of {self.candidate_windows} candidate",
                f"windows (dropped: {drops}) in {self.scenes} scenes; {self.agents} agents,",
                f"{self.single_agent_scenes} single-agent scene(s); masked {self.masked_history_steps} history",
                f"and {self.masked_future_steps} future steps; {self.unknown_velocity_steps} observed history",
                "step(s) without a velocity (set to 0)" + read,
            )
        )


def _dense(tracks: Tracks):
    """Vehicles x frames grids of positions, observation masks, given velocities and recorded spacings (NaN
    where none; None where the recording gives none)."""
    vids, v_index = np.unique(tracks.vehicle_id, return_inverse=True)
    frames = int(tracks.frame.max()) + 1
    pos = np.zeros((len(vids), frames, 2))
    seen = np.zeros((len(vids), frames), dtype=bool)
    pos[v_index, tracks.frame] = np.stack((tracks.x, tracks.y), -1)
    seen[v_index, tracks.frame] = True
    vel = None
    if tracks.vx is not None:
        vel = np.full((len(vids), frames, 2), np.nan)
        vel[v_index, tracks.frame] = np.stack((tracks.vx, tracks.vy), -1)
    spacing = None
    if tracks.spacing is not None:
        spacing = np.full((len(vids), frames), np.nan)
        spacing[v_index, tracks.frame] = tracks.spacing
    return vids, pos, seen, vel, spacing


def _recorded_spacing(spacing, members, window_of, t0, windows: int) -> np.ndarray:
    """Per window, the mean recorded spacing of its members at t0 that have one (NaN where none does, or the
    recording records none: ``spacing`` None)."""
    if spacing is None:
        return np.full(windows, np.nan)
    own = spacing[members, t0[window_of]]
    has = np.isfinite(own)
    total = np.bincount(window_of[has], weights=own[has], minlength=windows)
    count = np.bincount(window_of[has], minlength=windows)
    return np.where(count > 0, total / np.maximum(count, 1), np.nan)


def _gather(grid, rows, cols):
    """``grid[rows[:, None], cols]`` with out-of-range columns returned as zero / False."""
    inside = (cols >= 0) & (cols < grid.shape[1])
    values = grid[rows[:, None], np.clip(cols, 0, grid.shape[1] - 1)]
    mask_shape = inside.shape + (1,) * (values.ndim - inside.ndim)
    return np.where(inside.reshape(mask_shape), values, np.zeros((), values.dtype))


def history_velocities(pos, mask, dt):
    """Backward differences of ``[A, H, 2]`` positions within the history (never using the future).

    The first observed step of a segment takes the velocity of the step after it (still history);
    a step with no observed neighbour inside the history gets velocity 0; returns the velocities and the
    mask of those steps.
    """
    back = np.zeros_like(pos)
    back[:, 1:] = (pos[:, 1:] - pos[:, :-1]) / dt
    known = np.zeros_like(mask)
    known[:, 1:] = mask[:, 1:] & mask[:, :-1]
    fill = mask & ~known
    fill_from_next = fill.copy()
    fill_from_next[:, :-1] &= known[:, 1:]
    fill_from_next[:, -1] = False
    vel = np.where(known[..., None], back, 0.0)
    vel[:, :-1][fill_from_next[:, :-1]] = back[:, 1:][fill_from_next[:, :-1]]
    return vel, fill & ~fill_from_next


def _extent(config: WindowConfig, pos, target, t0, window_of, members, heading):
    """The members of each window within the radius or ``config.lateral_range`` of the target, the nearest up to
    ``config.max_agents`` (the target first): the window's agent count (before the cap), the kept
    ``window_of`` / ``members`` (still grouped by window) and how many the cap left out."""
    offset = pos[members, t0[window_of]] - pos[target[window_of], t0[window_of]]
    if config.neighbourhood == "radius":  # the road window holds the disc: keep the members inside it
        inside = np.hypot(*offset.T) <= config.neighbour_range
        window_of, members, offset = window_of[inside], members[inside], offset[inside]
    if config.lateral_range is not None:
        inside = np.abs(offset @ np.array([-heading[1], heading[0]])) <= config.lateral_range
        window_of, members, offset = window_of[inside], members[inside], offset[inside]
    window_agents = np.bincount(window_of, minlength=len(target))
    if config.max_agents is None:
        return window_agents, window_of, members, 0
    is_target = members == target[window_of]
    order = np.lexsort((np.hypot(*offset.T), ~is_target, window_of))  # by window, target first, then distance
    window_of, members = window_of[order], members[order]
    rank = np.arange(len(members)) - np.searchsorted(window_of, window_of)
    keep = rank < config.max_agents
    return window_agents, window_of[keep], members[keep], int((~keep).sum())


def _map_lanes(centerlines: np.ndarray, heading: np.ndarray, points: np.ndarray) -> np.ndarray:
    """The lanes across the road at each of ``points [W, 2]``: the lane centerlines ``[L, P, 2]`` that cover the
    point's position along the road, their lateral positions there clustered by half a :data:`LANE_WIDTH`."""
    normal = np.array([-heading[1], heading[0]])
    at = points @ heading
    lateral = np.full((len(points), len(centerlines)), np.nan)
    for k, line in enumerate(centerlines):  # a loop over the map's lanes, each vectorized over the windows
        along, across = line @ heading, line @ normal
        order = np.argsort(along)
        covers = (at >= along.min()) & (at <= along.max())
        lateral[covers, k] = np.interp(at[covers], along[order], across[order])
    lateral = np.sort(lateral, 1)  # NaN last
    known = np.isfinite(lateral)
    new_lane = np.diff(lateral, axis=1) > LANE_WIDTH / 2
    return known[:, 0].astype(np.int64) + (new_lane & known[:, 1:]).sum(1)


def _lanes_per_frame(tracks: Tracks, pos: np.ndarray, seen: np.ndarray, vids: np.ndarray, heading: np.ndarray):
    """The road's lanes at every frame ``[F]``: the distinct lane ids of all vehicles observed then, or, for
    vehicles without one (id 0), the distinct lateral bins of :data:`LANE_WIDTH` across the road."""
    lane = np.zeros(seen.shape, np.int64)
    lane[np.searchsorted(vids, tracks.vehicle_id), tracks.frame] = tracks.lane
    v, f = np.nonzero(seen)
    normal = np.array([-heading[1], heading[0]])
    lateral_bin = np.floor(pos[v, f] @ normal / LANE_WIDTH).astype(np.int64)
    key = np.where(lane[v, f] > 0, lane[v, f], 1_000_000 + lateral_bin - lateral_bin.min(initial=0))
    frames_keys = np.unique(np.stack((f, key), 1), axis=0)
    return np.bincount(frames_keys[:, 0], minlength=seen.shape[1])


def _candidate_windows(config: WindowConfig, vids, seen, first_frame: int, step: int, targets, report):
    """The (target row, t0 column) of every window to cut: a vehicle observed at a t0 on the stride grid, or
    the listed ``targets``, less those whose history or future is too short (each count of drops reported)."""
    hist = config.hist_steps
    first = np.where(seen.any(1), np.argmax(seen, 1), 0)
    last = seen.shape[1] - 1 - np.argmax(seen[:, ::-1], 1)
    if targets is None:
        target, t0 = np.nonzero(seen & (np.arange(seen.shape[1]) % config.stride == 0))
    else:
        offset = np.asarray(targets[:, 1], dtype=np.int64) - first_frame
        row = np.searchsorted(vids, targets[:, 0])
        on_grid = (offset % step == 0) & (offset >= 0) & (row < len(vids))
        on_grid[on_grid] &= vids[row[on_grid]] == targets[on_grid, 0]
        col = offset // step
        on_grid[on_grid] &= col[on_grid] < seen.shape[1]
        on_grid[on_grid] &= seen[row[on_grid], col[on_grid]]
        report.dropped[f"listed window not observed on the {config.hz:g} Hz grid"] = int((~on_grid).sum())
        target, t0 = row[on_grid], col[on_grid]
    report.candidate_windows = len(target)
    short_history = first[target] > t0 - hist
    short_future = ~short_history & (last[target] < t0 + config.min_future_steps)
    report.dropped.update(
        {
            f"history shorter than {config.hist_sec:g} s": int(short_history.sum()),
            f"future shorter than {config.min_future_steps / config.hz:g} s": int(short_future.sum()),
        }
    )
    keep = ~(short_history | short_future)
    report.kept_windows = int(keep.sum())
    return target[keep], t0[keep]


def _neighbours(config: WindowConfig, pos, seen, target, t0, heading):
    """Every window's members: the vehicles present at its t0 within ``neighbour_range`` along the road of its
    target (the projection on the road's ``heading``), found for all windows at once by binary search in the
    (frame, position along the road) order of all observations. Returns ``(window_of, members)``, grouped by
    window."""
    obs_v, obs_f = np.nonzero(seen)
    along = pos[obs_v, obs_f] @ heading
    span = float(np.ptp(along)) + 2 * config.neighbour_range + 1.0
    key = obs_f * span + (along - along.min())
    order = np.argsort(key, kind="stable")
    key, obs_v = key[order], obs_v[order]
    centre = t0 * span + (pos[target, t0] @ heading - along.min())
    lo = np.searchsorted(key, centre - config.neighbour_range, side="left")
    hi = np.searchsorted(key, centre + config.neighbour_range, side="right")
    counts = hi - lo
    window_of = np.repeat(np.arange(len(target)), counts)
    members = obs_v[np.arange(counts.sum()) - np.repeat(np.cumsum(counts) - counts, counts) + np.repeat(lo, counts)]
    return window_of, members


def _agent_states(config: WindowConfig, pos, seen, given_velocity, members, member_t0, report):
    """Histories ``x [M, H, 4]`` (positions and velocities), ``x_mask``, futures ``y [M, T, 2]`` and ``y_mask``
    of every (window, member) at once; the source's velocities where it gives them, backward differences
    within the history elsewhere. Counts masked and velocity-less steps into ``report``."""
    hist_cols = member_t0[:, None] + np.arange(-config.hist_steps, 1)
    fut_cols = member_t0[:, None] + np.arange(1, config.fut_steps + 1)
    x_pos, x_mask = _gather(pos, members, hist_cols), _gather(seen, members, hist_cols)
    y_pos, y_mask = _gather(pos, members, fut_cols), _gather(seen, members, fut_cols)
    velocity, unknown = history_velocities(x_pos, x_mask, 1.0 / config.hz)
    if given_velocity is not None:  # the source's velocities, differences only where a state lacks one
        given = _gather(np.nan_to_num(given_velocity, nan=np.inf), members, hist_cols)
        has = np.isfinite(given).all(-1) & x_mask
        report.velocities_from_positions = int((x_mask & ~has).sum())
        velocity = np.where(has[..., None], given, velocity)
        unknown = unknown & ~has
    report.unknown_velocity_steps = int(unknown.sum())
    report.masked_history_steps = int((~x_mask).sum())
    report.masked_future_steps = int((~y_mask).sum())
    return np.concatenate((x_pos, velocity), -1), x_mask, y_pos, y_mask


def cut_windows(tracks: Tracks, config: WindowConfig, dataset: str = "", targets: np.ndarray | None = None):
    """All scenes of one recording, each in the frame of its target at t0 (``location`` from the tracks).

    ``targets`` ``[W, 2]`` (vehicle id, frame in the recording's own numbering) lists the windows to cut
    instead of every ``config.stride``-th frame of every vehicle (e.g. the windows of a published split);
    listed frames off the ``config.hz`` grid are dropped and counted.

    Returns ``(scenes, target_keys, report)``; ``target_keys`` holds ``(recording, vehicle_id)`` of each
    scene's target (for splits by vehicle), per segment the list of those of its scored agents.
    """
    if targets is not None and config.per_segment:
        raise ValueError("cut_windows: listed targets make a scene each; scenes='per_segment' cannot take them")
    raw_rows = len(tracks)
    first_frame, step = int(tracks.frame.min()), int(round(tracks.hz / config.hz))
    tracks = tracks.resample(config.hz)
    report = WindowReport(recordings=1, rows=raw_rows, rows_resampled=len(tracks), vehicles=tracks.num_vehicles)
    report.read.update(tracks.read_report)
    vids, pos, seen, given_velocity, spacing = _dense(tracks)
    target, t0 = _candidate_windows(config, vids, seen, first_frame, step, targets, report)
    if not len(target):
        return [], [], report

    heading = np.array([np.cos(tracks.road_heading), np.sin(tracks.road_heading)])
    scored_in = None
    if config.per_segment:  # scenes centred on one window per segment and t0; scored_in: [vehicle, frame] -> scene
        along = pos[np.nonzero(seen)] @ heading
        centre, scene_of = _segment_scenes(t0, pos[target, t0] @ heading - along.min(), config.neighbour_range)
        scored_in = np.full(seen.shape, -1)
        scored_in[target, t0] = scene_of
        target, t0 = target[centre], t0[centre]
    report.scenes = len(target)
    window_of, members = _neighbours(config, pos, seen, target, t0, heading)
    window_agents, window_of, members, report.agents_beyond_cap = _extent(config, pos, target, t0, window_of, members,
                                                                          heading)  # fmt: skip
    counts = np.bincount(window_of, minlength=len(target))
    recorded_spacing = _recorded_spacing(spacing, members, window_of, t0, len(target))
    x, x_mask, y_pos, y_mask = _agent_states(config, pos, seen, given_velocity, members, t0[window_of], report)
    report.single_agent_scenes = int((counts == 1).sum())
    report.agents = int(counts.sum())

    lanes = _lanes_per_frame(tracks, pos, seen, vids, heading)[t0]
    if tracks.lanes is not None:  # the map's lanes across the road at the target, where the map covers it
        mapped = _map_lanes(tracks.lanes, heading, pos[target, t0])
        lanes = np.where(mapped > 0, mapped, lanes)
    is_centre = members == target[window_of]
    scored = is_centre if scored_in is None else scored_in[members, t0[window_of]] == window_of
    # Every scene in the frame of its target at t0 (Scene.to_agent_frame, for all windows at once).
    centre_row = np.flatnonzero(is_centre)
    centre_row = centre_row[np.unique(window_of[centre_row], return_index=True)[1]]  # each window's first
    heading = heading_at_t0(x[centre_row, :, :2], x_mask[centre_row], tracks.road_heading)
    centre = x[centre_row, -1, :2]
    moved = move_scene_arrays(x, x_mask, centre[window_of, None], heading[window_of, None], y_pos, y_mask)
    x, y_pos = moved["x"], moved["y"]
    scenes, keys = [], []
    bounds = np.concatenate(([0], np.cumsum(counts)))
    for w in range(len(target)):  # one Scene object per window (its arrays are slices of the batched ones)
        a, b = bounds[w], bounds[w + 1]
        vid, frame = int(vids[target[w]]), int(t0[w])
        lanes_moved = lane_mask = None
        if tracks.lanes is not None:  # each scene's own lanes and mask
            lane_mask = np.ones(tracks.lanes.shape[:2], bool)
            lanes_moved = move_to_frame({"lanes": (tracks.lanes, "point")}, {"lanes": lane_mask}, centre[w],
                                        float(heading[w]))["lanes"]  # fmt: skip
        scenes.append(
            Scene(
                x=x[a:b],
                x_mask=x_mask[a:b],
                agent_ids=vids[members[a:b]],
                target_mask=scored[a:b],
                y=y_pos[a:b],
                y_mask=y_mask[a:b],
                lane_pos=lanes_moved,
                dataset=dataset,
                lane_mask=lane_mask,
                lane_edges=tracks.lane_edges,
                location=tracks.location,
                scene_id=f"{tracks.name}/{vid}/{frame}",
                recording=tracks.name,
                t0=frame / config.hz,
                dt=1.0 / config.hz,
                origin=centre[w].copy(),
                theta=float(heading[w]),
                window_length=2 * config.neighbour_range,
                lane_count=int(lanes[w]),
                window_agents=int(window_agents[w]),
                recorded_spacing=None if np.isnan(recorded_spacing[w]) else float(recorded_spacing[w]),
            )
        )
        if scored_in is None:
            keys.append((tracks.name, vid))
        else:
            keys.append([(tracks.name, int(v)) for v in vids[members[a:b][scored[a:b]]]])
    return scenes, keys, report


def _segment_scenes(t0: np.ndarray, along: np.ndarray, length: float) -> tuple[np.ndarray, np.ndarray]:
    """Group windows (their t0 and position ``along`` the road) by t0 and road segment of ``length``: the
    window nearest each segment's middle (the scene's centre, so every window of the segment lies within
    ``length`` of it) and the scene of every window."""
    segment = np.floor(along / length).astype(np.int64)
    _, scene_of = np.unique(np.stack((t0, segment), 1), axis=0, return_inverse=True)
    scene_of = scene_of.reshape(-1)
    off_middle = np.abs(along - (segment + 0.5) * length)
    order = np.lexsort((off_middle, scene_of))
    first = np.searchsorted(scene_of[order], np.arange(scene_of.max() + 1))
    return order[first], scene_of
