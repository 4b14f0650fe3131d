"""Trajectories of one recording in long format: one row per (vehicle, frame)."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

#: The largest coordinate (m) a recording's world frame may hold: every format's local frame lies well within it.
MAX_COORDINATE_M = 1e5
#: The per-row arrays a recording may carry besides its ids, frames and positions (None where it does not).
OPTIONAL_ROWS = ("line", "vx", "vy", "spacing")
#: The longest span of frames a recording may cover (s): the vehicles x frames grid of its windows must fit.
MAX_SPAN_S = 24 * 3600.0


def leader_spacing(recorded: np.ndarray, where, error: type[ValueError] = ValueError) -> np.ndarray:
    """A recorded spacing column (m) as :attr:`Tracks.spacing`: 0 (the formats' "no leader") becomes NaN; a
    negative or non-finite spacing is an ``error`` naming the row (``where(row)``: its file and line)."""
    recorded = np.asarray(recorded, dtype=float)
    bad = np.flatnonzero(~(recorded >= 0))
    if len(bad):
        raise error(f"{where(bad[0])}: spacing to the leader {recorded[bad[0]]:g} m is not a distance >= 0 "
                         f"({len(bad)} such row(s))")  # fmt: skip
    return np.where(recorded > 0, recorded, np.nan)


@dataclass
class Tracks:
    """The vehicles of one recording, one row per (vehicle, frame), sorted by vehicle then frame.

    Positions are in metres in the recording's world frame; ``lateral``/``longitudinal`` name the axes
    (for NGSIM: ``x`` = Local_X across the road, ``y`` = Local_Y along it, so the road runs along +y).

    Args:
        name: recording name (unique within a dataset), e.g. the file stem.
        vehicle_id, frame: ``[R]`` int64 ids and frame numbers (frames count ``1 / hz`` seconds).
        x, y: ``[R]`` float64 positions (m).
        lane: ``[R]`` int64 lane ids (0 where unknown).
        hz: frame rate of ``frame``.
        source: file the rows came from; ``line``: ``[R]`` their line numbers there (for error messages).
        road_heading: direction of travel in the world frame (rad), the heading of a standing vehicle.
        location: where it was recorded (e.g. the portal's ``Location``); the name when not known.
        vx, vy: ``[R]`` velocities (m/s) where the source gives them (NaN where a row lacks one), or None:
            then scenes take velocities from position differences.
        spacing: ``[R]`` the recorded spacing to the leader ahead in the lane (front to front, m), NaN where a
            row has none (no leader), or None where the source records no spacing (NGSIM's ``Space_Headway``;
            highD's leaders): the regime labels then take the counted density (:mod:`swift_pyg.flow.statistics`).
        lanes: ``[L, P, 2]`` lane centerlines of the recording's map (world frame), or None;
            ``lane_edges`` ``[2, E]`` relations between them (lane j -> lane i), or None.
        read_report: what the reader left out or found while reading (reason -> count), for the dataset's
            report.
    """

    name: str
    vehicle_id: np.ndarray
    frame: np.ndarray
    x: np.ndarray
    y: np.ndarray
    lane: np.ndarray
    hz: float
    source: str = ""
    line: np.ndarray | None = None
    road_heading: float = np.pi / 2
    location: str = ""
    vx: np.ndarray | None = None
    vy: np.ndarray | None = None
    spacing: np.ndarray | None = None
    lanes: np.ndarray | None = None
    lane_edges: np.ndarray | None = None
    read_report: dict = field(default_factory=dict)

    def __post_init__(self):
        self.location = self.location or self.name
        order = np.lexsort((self.frame, self.vehicle_id))
        for name in ("vehicle_id", "frame", "x", "y", "lane", *OPTIONAL_ROWS):
            value = getattr(self, name)
            if value is not None:
                setattr(self, name, np.asarray(value)[order])
        self._check_ranges()

    def _where(self, row: int) -> str:
        where = self.source or f"recording {self.name!r}"
        return f"{where}, line {int(self.line[row])}" if self.line is not None else f"{where}, row {row}"

    def _check_ranges(self) -> None:
        """Rows outside physical ranges are an error naming the file and line: a coordinate beyond
        :data:`MAX_COORDINATE_M`, or frames spanning more than :data:`MAX_SPAN_S` (whose grid would not fit)."""
        for name in ("x", "y"):
            value = np.asarray(getattr(self, name), dtype=float)
            bad = np.flatnonzero(~(np.abs(value) <= MAX_COORDINATE_M))
            if len(bad):
                raise ValueError(
                    f"{self._where(bad[0])}: {name} = {value[bad[0]]:g} m lies outside +-{MAX_COORDINATE_M:g} m"
                )
        if len(self.frame):
            low, high = int(np.argmin(self.frame)), int(np.argmax(self.frame))
            span = (int(self.frame[high]) - int(self.frame[low])) / self.hz
            if span > MAX_SPAN_S:
                limit = f"a recording spans at most {MAX_SPAN_S / 3600:g} h"
                raise ValueError(f"{self._where(high)}: frame {int(self.frame[high])} lies {span / 3600:.0f} h after "
                                 f"the first ({self._where(low)}); {limit}")  # fmt: skip

    def __len__(self) -> int:
        return len(self.vehicle_id)

    @property
    def num_vehicles(self) -> int:
        return len(np.unique(self.vehicle_id))

    def resample(self, hz: float) -> Tracks:
        """Keep the frames on a ``hz`` grid aligned to the recording's first frame (10 Hz -> 5 Hz keeps
        every second frame). ``self.hz / hz`` must be a whole number."""
        step = self.hz / hz
        if abs(step - round(step)) > 1e-9 or step < 1:
            raise ValueError(
                f"recording {self.name!r}: cannot resample {self.hz} Hz to {hz} Hz "
                "(the ratio must be a whole number >= 1)"
            )
        step = int(round(step))
        offset = self.frame - self.frame.min()
        keep = offset % step == 0
        kept = {name: None if getattr(self, name) is None else getattr(self, name)[keep] for name in OPTIONAL_ROWS}
        return Tracks(
            self.name,
            self.vehicle_id[keep],
            offset[keep] // step,
            self.x[keep],
            self.y[keep],
            self.lane[keep],
            hz,
            self.source,
            road_heading=self.road_heading,
            location=self.location,
            lanes=self.lanes,
            lane_edges=self.lane_edges,
            read_report=self.read_report,
            **kept,
        )
