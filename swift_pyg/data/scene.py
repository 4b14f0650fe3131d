"""The scene: one moment t0 of traffic as plain numpy arrays, and its conversion to a PyG ``Data``.

A scene holds N agents with a history of H steps ending at t0 (inclusive) and a future of T steps after
t0, sampled every ``dt`` seconds. Missing steps are masked, never invented: masked entries are stored as
zeros. Every agent is observed at t0 (the step that defines the scene), so ``pos`` is always known.
Fields and shapes follow the scene contract (``docs/data_contract.md``).
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, field

import numpy as np
import torch
from torch_geometric.data import Data

from .frame import compose_frame, heading_at_t0, move_scene_arrays, to_world

#: Names of the per-step history features; datasets may append more after these four.
BASE_FEATURES = ("x", "y", "vx", "vy")
#: Fields whose rows need their own batch vector when scenes are batched (``DataLoader(..., follow_batch=...)``):
#: the lanes, ``lane_pos_batch``.
FOLLOW_BATCH = ["lane_pos"]


class SceneError(ValueError):
    """A scene that breaks the data contract; the message names the scene and the field."""


@dataclass
class Scene:
    """One scene of N agents (see the module docstring).

    Args:
        x: ``[N, H, F]`` history features, the first four being x, y, vx, vy (m, m/s).
        x_mask: ``[N, H]`` observed history steps; ``x_mask[:, -1]`` (t0) must be all true.
        agent_ids: ``[N]`` integer ids of the agents in their source data.
        target_mask: ``[N]`` agents whose prediction is scored (at least one).
        y: ``[N, T, 2]`` future positions, or ``None`` at inference time.
        y_mask: ``[N, T]`` valid future steps (required with ``y``).
        lane_pos, lane_mask: ``[L, P, 2]`` / ``[L, P]`` optional lane centerlines.
        lane_edges: ``[2, E]`` optional relations between those lanes (lane j -> lane i, e.g. successors and
            neighbours), for the map encoder's lane graph.
        dataset, location, scene_id: where the scene comes from.
        recording: the recording within the dataset (agent ids are unique within one): with ``agent_ids`` the
            key of a vehicle, e.g. for a training subset by vehicle.
        t0: time of the scene's last history step in the source recording (s).
        dt: sampling interval (s).
        origin, theta: the scene frame: world = R(theta) @ local + origin. Zero for a world-frame scene.
        feature_names: names of the F history features.
        window_length, lane_count, window_agents: the length of road (m) the scene's window covers, the
            road's lanes there and the agents in the window (more than the scene's where it was capped), where
            known: the density of Definitions 2-4 is counted from them (:func:`swift_pyg.flow.scene_statistics`).
        recorded_spacing: the mean of the spacings to their leaders (m) that the recording gives for the scene's
            agents at t0, where it gives any (NGSIM's ``Space_Headway``, highD's preceding vehicles); the regime
            labels take it before the counted density.
    """

    x: np.ndarray
    x_mask: np.ndarray
    agent_ids: np.ndarray
    target_mask: np.ndarray
    y: np.ndarray | None = None
    y_mask: np.ndarray | None = None
    lane_pos: np.ndarray | None = None
    lane_mask: np.ndarray | None = None
    lane_edges: np.ndarray | None = None
    dataset: str = ""
    location: str = ""
    scene_id: str = ""
    recording: str = ""
    t0: float = 0.0
    dt: float = 0.2
    origin: np.ndarray = field(default_factory=lambda: np.zeros(2))
    theta: float = 0.0
    feature_names: tuple[str, ...] = BASE_FEATURES
    window_length: float | None = None
    lane_count: int | None = None
    window_agents: int | None = None
    recorded_spacing: float | None = None

    def __post_init__(self):
        self.validate()

    @property
    def num_agents(self) -> int:
        return int(self.x.shape[0])

    @property
    def pos(self) -> np.ndarray:
        """``[N, 2]`` positions at t0."""
        return self.x[:, -1, :2]

    def _fail(self, name: str, problem: str):
        raise SceneError(f"scene {self.scene_id!r} ({self.dataset or 'no dataset'}): field {name!r} {problem}")

    def _check_finite(self, name: str, value: np.ndarray):
        bad = ~np.isfinite(value)
        if bad.any():
            index = tuple(int(i) for i in np.argwhere(bad)[0])
            self._fail(name, f"holds {bad.sum()} non-finite value(s), the first at index {index}")

    def validate(self):
        """Check shapes, dtypes, masks and finiteness; raise :class:`SceneError` naming the field."""
        if self.x.ndim != 3 or self.x.shape[2] < 4:
            self._fail("x", f"must be [N, H, F>=4], got shape {self.x.shape}")
        n, h, f = self.x.shape
        if n == 0:
            self._fail("x", "is empty: a scene needs at least one agent")
        if len(self.feature_names) != f:
            self._fail("feature_names", f"names {len(self.feature_names)} features but x has {f}")
        expected = {"x_mask": (n, h), "agent_ids": (n,), "target_mask": (n,), "origin": (2,)}
        if self.y is not None:
            expected.update(y=(n, self.y.shape[1], 2), y_mask=(n, self.y.shape[1]))
        elif self.y_mask is not None:
            self._fail("y_mask", "is given without y")
        if (self.lane_pos is None) != (self.lane_mask is None):
            self._fail("lane_mask", "and lane_pos must be given together")
        if self.lane_pos is not None:
            expected.update(lane_pos=(*self.lane_pos.shape[:2], 2), lane_mask=self.lane_pos.shape[:2])
        if self.lane_edges is not None:
            lanes = 0 if self.lane_pos is None else len(self.lane_pos)
            if self.lane_edges.ndim != 2 or self.lane_edges.shape[0] != 2:
                self._fail("lane_edges", f"must be [2, E], got shape {self.lane_edges.shape}")
            if self.lane_edges.size and (self.lane_edges.min() < 0 or self.lane_edges.max() >= lanes):
                self._fail("lane_edges", f"refers to lanes outside 0..{lanes - 1}")
        for name, shape in expected.items():
            value = getattr(self, name)
            if value is None or tuple(value.shape) != shape:
                self._fail(name, f"must have shape {shape}, got {None if value is None else value.shape}")
        for name in ("x_mask", "target_mask", "y_mask", "lane_mask"):
            value = getattr(self, name)
            if value is not None and value.dtype != np.bool_:
                self._fail(name, f"must be bool, got {value.dtype}")
        for name in ("x", "y", "lane_pos", "origin"):
            if getattr(self, name) is not None:
                self._check_finite(name, getattr(self, name))
        if not np.isfinite(self.theta):
            self._fail("theta", "is not finite")
        if not self.x_mask[:, -1].all():
            self._fail("x_mask", f"is false at t0 for agent(s) {self.agent_ids[~self.x_mask[:, -1]].tolist()}")
        if not self.target_mask.any():
            self._fail("target_mask", "selects no agent")
        if len(np.unique(self.agent_ids)) != n:
            self._fail("agent_ids", "holds duplicates")
        if not self.dt > 0:
            self._fail("dt", f"must be positive, got {self.dt}")

    def vehicle_keys(self) -> list[tuple[str, int]]:
        """``(recording, agent id)`` of every scored agent (``target_mask``), in order."""
        return [(self.recording, int(v)) for v in self.agent_ids[self.target_mask]]

    def to_agent_frame(self, agent: int | None = None, default_heading: float = 0.0) -> Scene:
        """This scene in the frame of ``agent`` (default: the first target) at t0.

        The new frame is centred on the agent's position at t0 and rotated so that its heading (from its
        observed history, see :func:`heading_at_t0`) points along +x. Positions, velocities, the future
        and the lanes move; ``origin``/``theta`` compose, so :meth:`to_world` maps the new frame to the world.
        """
        agent = int(np.flatnonzero(self.target_mask)[0]) if agent is None else int(agent)
        heading = heading_at_t0(self.x[agent, :, :2], self.x_mask[agent], default_heading)
        centre = self.x[agent, -1, :2].copy()
        moved = move_scene_arrays(self.x, self.x_mask, centre, heading, self.y, self.y_mask, self.lane_pos,
                                  self.lane_mask)  # fmt: skip
        origin, theta = compose_frame(self.origin, self.theta, centre, heading)
        return dataclasses.replace(self, origin=origin, theta=theta, **moved)

    def to_world(self, points: np.ndarray) -> np.ndarray:
        """Map ``[..., 2]`` points of this scene's frame (e.g. predictions) back to the world frame."""
        return to_world(points, self.origin, self.theta)


class SceneData(Data):
    """A scene's ``Data``: as PyG's, with ``lane_edge_index`` counted in lanes (``lane_pos``) when batched."""

    def __inc__(self, key, value, *args, **kwargs):
        if key == "lane_edge_index":
            return self.lane_pos.size(0)
        return super().__inc__(key, value, *args, **kwargs)


torch.serialization.add_safe_globals([SceneData])  # cached datasets load with torch.load(weights_only=True)


def scene_to_data(scene: Scene) -> Data:
    """Convert a :class:`Scene` to a ``torch_geometric.data.Data`` with the fields of ``docs/data_contract.md``.

    Per-agent fields are node-level (``x``, ``x_mask``, ``y``, ``y_mask``, ``pos``, ``target_mask``,
    ``agent_id``); ``lane_pos``/``lane_mask`` are stacked along their first dimension by ``Batch``;
    ``origin`` ``[1, 2]``, ``theta`` ``[1]``, ``t0`` ``[1]``, ``recorded_spacing`` ``[1]`` (NaN where the
    recording gives none) and, where known, ``window_length`` ``[1]`` and ``lane_count`` ``[1]`` are per scene;
    strings stay attributes;
    ``lane_edges`` become ``lane_edge_index``, offset by the lanes of the scenes before it in a batch.
    """
    data = SceneData(
        x=torch.from_numpy(scene.x).float(),
        x_mask=torch.from_numpy(scene.x_mask),
        pos=torch.from_numpy(scene.pos.copy()).float(),
        target_mask=torch.from_numpy(scene.target_mask),
        agent_id=torch.from_numpy(scene.agent_ids.astype(np.int64)),
        origin=torch.from_numpy(scene.origin).float().view(1, 2),
        theta=torch.tensor([scene.theta], dtype=torch.float),
        t0=torch.tensor([scene.t0], dtype=torch.float64),
        recorded_spacing=torch.tensor([math.nan if scene.recorded_spacing is None else scene.recorded_spacing]),
        dt=scene.dt,
        dataset=scene.dataset,
        location=scene.location,
        scene_id=scene.scene_id,
    )
    if scene.y is not None:
        data.y = torch.from_numpy(scene.y).float()
        data.y_mask = torch.from_numpy(scene.y_mask)
    if scene.lane_pos is not None:
        data.lane_pos = torch.from_numpy(scene.lane_pos).float()
        data.lane_mask = torch.from_numpy(scene.lane_mask)
    if scene.lane_edges is not None:
        data.lane_edge_index = torch.from_numpy(scene.lane_edges.astype(np.int64))
    if scene.window_length is not None and scene.lane_count is not None:
        data.window_length = torch.tensor([scene.window_length], dtype=torch.float)
        data.lane_count = torch.tensor([scene.lane_count], dtype=torch.float)
        agents = scene.num_agents if scene.window_agents is None else scene.window_agents
        data.window_agents = torch.tensor([agents], dtype=torch.float)
    return data
