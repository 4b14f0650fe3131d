"""Scene statistics F_s for a batch of scenes at once (masked), and the regime labels of Definitions 2-4.

Scenes are in their target's frame (x along the road, y across it). Statistics, per scene:

=================  =======  ==================================================================
``mean_speed``     m/s      mean speed of the agents at t0
``speed_std``      m/s      standard deviation of those speeds
``density``        veh/km   per lane: agents / (lanes x window length), Definitions 2-4's k
``mean_spacing``   m        ``s0 = 1 / k`` (``1000 / density``)
``time_headway``   s        ``mean_spacing / mean_speed``
``accel_std``      m/s²     standard deviation of the longitudinal acceleration at t0
``agents``         -        agents in the scene
``lanes``          -        the road's lanes at the scene
=================  =======  ==================================================================

The mean spacing ``s0`` comes from the first source a scene has (:data:`SPACING_SOURCES`, and
:func:`spacing_sources` says which each scene took):

1. ``recorded``: the spacings to their leaders that the recording gives for the scene's agents at t0, averaged
   (``recorded_spacing``: NGSIM's ``Space_Headway``, highD's preceding vehicles, the simulator's own). A
   recording that misses vehicles (the US-101 file holds a fraction of the road's traffic) still gives each
   recorded vehicle's true distance to its leader, where counting its vehicles would not.
2. ``counted``: the scene's agents over its window's lane-kilometres (``window_length`` and ``lane_count``,
   which the datasets store on each scene), ``s0 = 1 / k``.
3. ``lane gaps``: a scene without either (a hand-made one) takes the mean gap between consecutive agents of a
   lane (lanes from the lateral position / ``lane_width``), and ``max_spacing`` (open road) where no two agents
   share a lane.

Every source is capped at ``max_spacing``.
"""

from __future__ import annotations

import numpy as np
import torch
from torch import Tensor

from .ovm import OptimalVelocityModel

STAT_NAMES = ("mean_speed", "speed_std", "density", "mean_spacing", "time_headway", "accel_std", "agents", "lanes")
REGIMES = ("free", "synchronized", "congested")
#: Where a scene's mean spacing comes from, in the order they are tried (see the module docstring).
SPACING_SOURCES = ("recorded", "counted", "lane gaps")
LANE_WIDTH = 3.7
MAX_SPACING = 200.0


def _scatter_mean(values: Tensor, index: Tensor, size: int) -> tuple[Tensor, Tensor]:
    total = torch.zeros(size, dtype=values.dtype, device=values.device).index_add_(0, index, values)
    count = torch.zeros(size, dtype=values.dtype, device=values.device).index_add_(0, index, torch.ones_like(values))
    return total / count.clamp(min=1), count


def _lane_gaps(x: Tensor, batch: Tensor, b: int, lane_width: float, max_spacing: float) -> tuple[Tensor, Tensor]:
    """The fallback without a window: mean gap between consecutive agents of a lane (lanes from the lateral
    position), ``max_spacing`` where no two share one; and the occupied lanes, per scene."""
    lane = torch.round(x[:, -1, 1] / lane_width).long()
    lane_key = batch * 100_000 + lane - lane.min()
    order = torch.argsort(lane_key.double() * 1e7 + x[:, -1, 0].double(), stable=True)
    key_sorted, along = lane_key[order], x[order, -1, 0]
    same = key_sorted[1:] == key_sorted[:-1]
    spacing, pairs = _scatter_mean((along[1:] - along[:-1])[same], batch[order][1:][same], b)
    spacing = torch.where(pairs > 0, spacing.clamp(max=max_spacing), torch.full_like(spacing, max_spacing))
    first_of_lane = torch.cat((torch.ones(1, dtype=torch.bool, device=x.device), ~same))
    return spacing, torch.bincount(batch[order][first_of_lane], minlength=b).to(x.dtype)


def _mean_spacing(
    x: Tensor,
    batch: Tensor,
    b: int,
    agents: Tensor,
    lane_width: float,
    max_spacing: float,
    window_length: Tensor | None,
    lane_count: Tensor | None,
    window_agents: Tensor | None,
    recorded_spacing: Tensor | None,
) -> tuple[Tensor, Tensor, Tensor]:
    """Each scene's mean spacing ``s0`` from the first source it has (the module docstring), its lanes, and the
    source's index into :data:`SPACING_SOURCES`, all ``[B]``."""
    if window_length is not None and lane_count is not None:  # Definitions 2-4: s0 = 1 / k, k counted
        lanes = lane_count.to(x.dtype).view(b).clamp(min=1)
        counted = agents if window_agents is None else window_agents.to(x.dtype).view(b)
        spacing = (lanes * window_length.to(x.dtype).view(b) / counted).clamp(max=max_spacing)
        source = torch.full((b,), SPACING_SOURCES.index("counted"), device=x.device)
    else:
        spacing, lanes = _lane_gaps(x, batch, b, lane_width, max_spacing)
        source = torch.full((b,), SPACING_SOURCES.index("lane gaps"), device=x.device)
    if recorded_spacing is not None:
        recorded = recorded_spacing.to(x.dtype).view(b)
        spacing = torch.where(recorded.isfinite(), recorded.clamp(max=max_spacing), spacing)
        source = torch.where(recorded.isfinite(), SPACING_SOURCES.index("recorded"), source)
    return spacing, lanes, source


def scene_statistics(
    x: Tensor,
    x_mask: Tensor,
    batch: Tensor | None = None,
    dt=0.2,
    lane_width: float = LANE_WIDTH,
    max_spacing: float = MAX_SPACING,
    window_length: Tensor | None = None,
    lane_count: Tensor | None = None,
    window_agents: Tensor | None = None,
    recorded_spacing: Tensor | None = None,
    sources: bool = False,
) -> Tensor | tuple[Tensor, Tensor]:
    """F_s ``[B, len(STAT_NAMES)]`` of the scenes of a PyG batch (see the module docstring).

    ``dt`` is the step (s), a float or per scene ``[B]`` (``batch.dt``); ``window_length`` (m), ``lane_count``
    and ``window_agents`` (agents in the window, when the scene was capped) ``[B]``: each scene's window, for the
    counted density; ``recorded_spacing`` ``[B]`` (m, NaN where a scene has none): the recorded mean spacing,
    taken first (:func:`data_statistics` reads them from a batch). ``sources``: also return each scene's index
    into :data:`SPACING_SOURCES` ``[B]``.
    """
    if x.size(0) == 0:
        raise ValueError("scene_statistics: no agents")
    batch = torch.zeros(x.size(0), dtype=torch.long, device=x.device) if batch is None else batch
    b = int(batch.max()) + 1
    dt = torch.as_tensor(dt, dtype=x.dtype, device=x.device).expand(b)
    speed = torch.linalg.vector_norm(x[:, -1, 2:4], dim=-1)
    mean_speed, agents = _scatter_mean(speed, batch, b)
    speed_var, _ = _scatter_mean((speed - mean_speed[batch]) ** 2, batch, b)
    # Longitudinal acceleration at t0 from the last two velocities (where both are observed).
    known = x_mask[:, -1] & x_mask[:, -2] if x.size(1) > 1 else torch.zeros_like(x_mask[:, -1])
    accel = (x[:, -1, 2] - x[:, -2, 2]) / dt[batch] if x.size(1) > 1 else torch.zeros_like(speed)
    accel_mean, accel_count = _scatter_mean(accel[known], batch[known], b)
    accel_var, _ = _scatter_mean((accel[known] - accel_mean[batch[known]]) ** 2, batch[known], b)
    spacing, lanes, source = _mean_spacing(
        x, batch, b, agents, lane_width, max_spacing, window_length, lane_count, window_agents, recorded_spacing
    )
    stats = torch.stack(
        (
            mean_speed,
            speed_var.sqrt(),
            1000.0 / spacing,
            spacing,
            spacing / mean_speed.clamp(min=0.1),
            accel_var.sqrt(),
            agents,
            lanes,
        ),
        -1,
    )
    return (stats, source) if sources else stats


def regime_of_spacing(s0, model: OptimalVelocityModel = OptimalVelocityModel()):
    """Regime of a mean spacing ``s0`` (m; a tensor or numpy array), Definitions 2-4:

    * synchronized (1): linearly unstable, ``V'(s0) >= a/2`` (Definition 2);
    * free (0): stable on the large-spacing side of the V' hump (``s0`` above the peak of V', where
      V' -> 0 and V -> free speed; Definition 3);
    * congested (2): stable on the small-spacing side (V -> 0; Definition 4).

    The thresholds are those of ``model`` (its V and sensitivity ``a``); see
    :meth:`OptimalVelocityModel.unstable_band`.
    """
    xp = torch if isinstance(s0, Tensor) else np
    return xp.where(~model.is_stable(s0), 1, xp.where(s0 > model.peak_spacing, 0, 2))


def classify_regime(stats: Tensor, model: OptimalVelocityModel = OptimalVelocityModel()) -> Tensor:
    """Regime per scene from its statistics: :func:`regime_of_spacing` of ``s0 = 1 / k``, the mean spacing."""
    return regime_of_spacing(stats[..., STAT_NAMES.index("mean_spacing")], model).long()


#: The optional fields of a scene that :func:`data_statistics` reads where they are given.
OPTIONAL_FIELDS = ("window_length", "lane_count", "window_agents", "recorded_spacing")
#: Every field of a scene that :func:`data_statistics` reads (a batch of scenes needs these alone).
STATISTICS_FIELDS = ("x", "x_mask", "dt", *OPTIONAL_FIELDS)


def _batch_inputs(data) -> dict:
    """The keyword arguments of :func:`scene_statistics` that a ``Data`` or ``Batch`` carries."""
    return {"batch": getattr(data, "batch", None), "dt": data.dt, **{name: data.get(name) for name in OPTIONAL_FIELDS}}


def data_statistics(data, lane_width: float = LANE_WIDTH) -> Tensor:
    """:func:`scene_statistics` of a ``Data`` or ``Batch`` of scenes, with their recorded spacings and windows
    where they carry them."""
    return scene_statistics(data.x, data.x_mask, lane_width=lane_width, **_batch_inputs(data))


def spacing_sources(data, lane_width: float = LANE_WIDTH) -> Tensor:
    """``[B]`` index into :data:`SPACING_SOURCES` of the source each scene's mean spacing came from (in
    :func:`data_statistics`)."""
    return scene_statistics(data.x, data.x_mask, lane_width=lane_width, sources=True, **_batch_inputs(data))[1]
