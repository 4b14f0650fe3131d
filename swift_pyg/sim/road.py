"""Road geometry: a straight multi-lane highway with an optional on-ramp and an optional lane drop.

Lanes are numbered from the left (0 = leftmost, NGSIM's Lane_ID 1). An on-ramp adds an acceleration lane
on the right (index ``lanes``) over ``[position, position + length]``; its vehicles must merge left before
it ends. A lane drop closes the rightmost through lane from ``position`` on. Every lane is one interval
``[start, end]``; a lane that ends before the end of the road acts as a standing obstacle at its end.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np


@dataclass(frozen=True)
class OnRamp:
    """Acceleration lane merging into the rightmost lane: start (m), length (m), inflow (veh/h)."""

    position: float = 1000.0
    length: float = 250.0
    demand: float = 600.0
    entry_speed: float = 20.0


@dataclass(frozen=True)
class LaneDrop:
    """The rightmost through lane ends at ``position`` (m): a bottleneck."""

    position: float = 1500.0


@dataclass(frozen=True)
class Road:
    """A highway of ``lanes`` lanes and ``length`` metres (see the module docstring)."""

    length: float = 2000.0
    lanes: int = 3
    lane_width: float = 12 * 0.3048
    on_ramp: OnRamp | None = field(default_factory=OnRamp)
    lane_drop: LaneDrop | None = None

    def __post_init__(self):
        if self.lanes < 1 or self.length <= 0:
            raise ValueError(f"a road needs at least one lane and a positive length, got {self}")
        if self.lane_drop is not None and self.lanes < 2:
            raise ValueError("a lane drop needs at least two lanes")
        if self.on_ramp is not None and self.on_ramp.position + self.on_ramp.length > self.length:
            raise ValueError("the on-ramp must end before the end of the road")

    @property
    def num_lanes(self) -> int:
        """Through lanes plus the acceleration lane, if any."""
        return self.lanes + (self.on_ramp is not None)

    def lane_extent(self) -> tuple[np.ndarray, np.ndarray]:
        """``(start, end)`` in metres of every lane, through lanes first."""
        start = np.zeros(self.num_lanes)
        end = np.full(self.num_lanes, float(self.length))
        if self.lane_drop is not None:
            end[self.lanes - 1] = self.lane_drop.position
        if self.on_ramp is not None:
            start[-1] = self.on_ramp.position
            end[-1] = self.on_ramp.position + self.on_ramp.length
        return start, end

    def lane_centre(self, lane):
        """Lateral position (m, from the left edge) of the centre of ``lane``."""
        return (np.asarray(lane) + 0.5) * self.lane_width
