import dataclasses
import re

import numpy as np
import pytest

from swift_pyg.data import Tracks, WindowConfig, cut_windows, read_ngsim, scene_to_data, write_ngsim_raw
from swift_pyg.data.frame import rotate

from ..conftest import convoy_columns


def convoy_tracks(drop_rows=(), **kwargs):
    cols = convoy_columns(**kwargs)
    keep = np.ones(len(cols["Vehicle_ID"]), bool)
    keep[list(drop_rows)] = False
    return Tracks(
        "convoy",
        cols["Vehicle_ID"][keep],
        cols["Frame_ID"][keep],
        cols["Local_X"][keep],
        cols["Local_Y"][keep],
        cols["Lane_ID"][keep],
        hz=10.0,
    )


def reference_windows(tracks: Tracks, config: WindowConfig):
    """Straight from the definition, one window at a time: {(vehicle, t0): sorted neighbour ids}."""
    t = tracks.resample(config.hz)
    out = {}
    for v in np.unique(t.vehicle_id):
        frames = t.frame[t.vehicle_id == v]
        for t0 in frames:
            if (
                t0 % config.stride
                or frames.min() > t0 - config.hist_steps
                or frames.max() < t0 + config.min_future_steps
            ):
                continue
            y0 = t.y[(t.vehicle_id == v) & (t.frame == t0)][0]
            present = t.frame == t0
            near = present & (np.abs(t.y - y0) <= config.neighbour_range)
            out[(int(v), int(t0))] = sorted(t.vehicle_id[near].tolist())
    return out


@pytest.mark.parametrize(
    "config",
    [
        WindowConfig(),
        WindowConfig(stride_sec=0.2, neighbour_range=12.0),
        WindowConfig(min_future_sec=1.0, hist_sec=2.0),
    ],
)
def test_windows_match_the_definition(config):
    tracks = convoy_tracks(drop_rows=range(40, 60))  # a gap in vehicle 1's track
    scenes, keys, report = cut_windows(tracks, config)
    expected = reference_windows(tracks, config)
    got = {(k[1], round(s.t0 * config.hz)): sorted(s.agent_ids.tolist()) for s, k in zip(scenes, keys)}
    assert got == expected
    assert report.kept_windows == len(expected)
    assert report.candidate_windows == report.kept_windows + sum(report.dropped.values())
    assert report.agents == sum(s.num_agents for s in scenes)
    for s, k in zip(scenes, keys):
        assert s.agent_ids[s.target_mask].tolist() == [k[1]]
        assert s.x.shape[1] == config.hist_steps + 1 and s.y.shape[1] == config.fut_steps


def test_masks_gaps_and_partial_futures_and_counts_them():
    config = WindowConfig(min_future_sec=1.0)
    tracks = convoy_tracks(drop_rows=range(40, 60))  # vehicle 1, frames 41..60 (10 Hz) missing
    scenes, _, report = cut_windows(tracks, config)
    assert report.masked_history_steps == sum(int((~s.x_mask).sum()) for s in scenes) > 0
    assert report.masked_future_steps == sum(int((~s.y_mask).sum()) for s in scenes) > 0
    partial = [s for s in scenes if not s.y_mask[s.target_mask].all()]
    assert partial, "targets near the end of their track keep a masked, partial future"
    for s in scenes:
        assert np.all(s.x[~s.x_mask] == 0) and np.all(s.y[~s.y_mask] == 0)


def test_scenes_are_in_the_target_frame_with_velocities_from_the_past_only():
    scenes, _, report = cut_windows(convoy_tracks(), WindowConfig())
    for s in scenes:
        target = s.x[s.target_mask][0]
        assert np.allclose(target[-1, :2], 0.0)
        assert np.allclose(target[:, 2:4], [10.0, 0.0], atol=1e-6)  # along +x at the convoy's speed
        assert s.theta == pytest.approx(np.pi / 2)
        assert np.allclose(s.to_world(s.y[s.target_mask][0])[:, 0], s.to_world(target[:, :2])[-1, 0])
    # A vehicle seen only at t0 has no velocity from its past: 0, and counted.
    assert report.unknown_velocity_steps == sum(
        int(((s.x_mask.sum(1) == 1) & (s.x[:, -1, 2:4] == 0).all(1)).sum()) for s in scenes
    )


def test_every_scene_is_moved_as_scene_to_agent_frame_moves_it():
    """cut_windows moves all windows to their targets' frames at once: each scene is the one Scene.to_agent_frame
    makes of it in the world frame (lanes included)."""
    rng = np.random.default_rng(0)
    tracks = convoy_tracks(n_vehicles=6, frames=150)
    tracks = dataclasses.replace(
        tracks, x=tracks.x + rng.normal(scale=0.3, size=len(tracks)), lanes=rng.normal(scale=30, size=(3, 5, 2))
    )
    scenes, _, _ = cut_windows(tracks, WindowConfig())
    assert scenes
    for s in scenes:
        cos, sin = np.cos(s.theta), np.sin(s.theta)
        world = dataclasses.replace(
            s,
            x=np.concatenate((s.to_world(s.x[..., :2]), rotate(s.x[..., 2:], cos, sin)), -1) * s.x_mask[..., None],
            y=s.to_world(s.y) * s.y_mask[..., None],
            lane_pos=tracks.lanes,
            origin=np.zeros(2),
            theta=0.0,
        )
        again = world.to_agent_frame(int(np.flatnonzero(s.target_mask)[0]), tracks.road_heading)
        for name in ("x", "y", "lane_pos", "origin"):
            np.testing.assert_allclose(getattr(again, name), getattr(s, name), atol=1e-9, err_msg=name)
        assert again.theta == pytest.approx(s.theta, abs=1e-12)


@pytest.mark.reliability("windows and ranges", "counted skip")
def test_single_agent_scenes_are_kept_and_counted():
    tracks = convoy_tracks(n_vehicles=2, spacing=200.0, frames=120)
    scenes, _, report = cut_windows(tracks, WindowConfig())
    assert scenes and all(s.num_agents == 1 for s in scenes)
    assert report.single_agent_scenes == len(scenes)
    assert "single-agent" in report.summary()


def test_nothing_to_cut_reports_why():
    scenes, keys, report = cut_windows(convoy_tracks(frames=40), WindowConfig())
    assert scenes == [] and keys == [] and report.kept_windows == 0
    assert report.dropped["history shorter than 3 s"] > 0


@pytest.mark.reliability("windows and ranges", "clear error")
@pytest.mark.parametrize(
    "fields, message",
    [
        ({"hist_sec": 0.3}, "hist_sec=0.3 s is not a whole number of steps"),
        ({"min_future_sec": 6.0}, "min_future_sec must lie in"),
        ({"neighbour_range": 0}, "neighbour_range must be a positive number, got 0"),
        ({"neighbour_range": -10}, "neighbour_range must be a positive number"),
        ({"neighbour_range": float("nan")}, "neighbour_range must be a positive number"),
        ({"neighbour_range": "100"}, "neighbour_range must be a positive number, got '100'"),
        ({"fut_sec": 0}, "fut_sec must be a positive number"),
        ({"stride_sec": 0}, "stride_sec must be a positive number"),
        ({"lateral_range": 0}, "lateral_range must be a positive number"),
        ({"hist_sec": -1}, "hist_sec must be a number >= 0"),
        ({"max_agents": 0}, "max_agents must be a whole number >= 1"),
        ({"hz": 0}, "hz must be a positive number"),
    ],
)
def test_invalid_windows_are_refused_at_construction(fields, message):
    """A window that cannot hold a scene (no extent, no future, no agent) is an error naming the field, never a
    dataset of infinite densities and NaN losses."""
    with pytest.raises(ValueError, match=re.escape(message)):
        WindowConfig(**fields)


@pytest.mark.reliability("windows and ranges", "clear error")
def test_a_resampling_the_tracks_cannot_take_is_an_error():
    with pytest.raises(ValueError, match="cannot resample 10.0 Hz to 3.0 Hz"):
        convoy_tracks().resample(3.0)


def test_the_scene_extent_lateral_range_and_agent_cap(tmp_path):
    """The scene's extent is a choice: along the road (neighbour_range), across it (lateral_range) and a cap on
    agents (the target and its nearest; the rest counted, and still in the density)."""
    import torch

    from swift_pyg.flow import STAT_NAMES, data_statistics

    write_ngsim_raw(tmp_path / "c.txt", convoy_columns(n_vehicles=40, frames=160, spacing=4.0, lanes=3))
    tracks = read_ngsim(tmp_path / "c.txt")[0]
    wide, _, _ = cut_windows(tracks, WindowConfig(neighbour_range=40.0))
    one_lane, _, _ = cut_windows(tracks, WindowConfig(neighbour_range=40.0, lateral_range=1.0))
    capped, _, report = cut_windows(tracks, WindowConfig(neighbour_range=40.0, max_agents=5))
    assert max(s.num_agents for s in wide) > 5 and all(s.num_agents <= 5 for s in capped)
    assert all(np.abs(s.x[:, -1, 1]).max() <= 1.0 + 1e-6 for s in one_lane)
    assert report.agents_beyond_cap == sum(s.num_agents for s in wide) - sum(s.num_agents for s in capped)
    for full, cap in zip(wide, capped, strict=True):
        assert cap.target_mask[0] and cap.window_agents == full.num_agents  # the target first, the count kept
        d_full, d_cap = (data_statistics(scene_to_data(s)) for s in (full, cap))
        assert torch.allclose(d_full[0, STAT_NAMES.index("density")], d_cap[0, STAT_NAMES.index("density")])


@pytest.mark.parametrize("neighbour_range", [12.0, 40.0])
def test_per_segment_scenes_score_every_window_once(tmp_path, neighbour_range):
    """A scene per road segment and t0 scores the very windows of one scene per target, each once, within
    neighbour_range of the scene's centre, in fewer scenes."""
    write_ngsim_raw(tmp_path / "c.txt", convoy_columns(n_vehicles=40, frames=160, spacing=4.0, lanes=3))
    tracks = read_ngsim(tmp_path / "c.txt")[0]
    per_target, target_keys, _ = cut_windows(tracks, WindowConfig(neighbour_range=neighbour_range))
    config = WindowConfig(neighbour_range=neighbour_range, scenes="per_segment")
    scenes, keys, report = cut_windows(tracks, config)
    expected = sorted((k[1], round(s.t0 * config.hz)) for s, k in zip(per_target, target_keys))
    got = sorted((int(v), round(s.t0 * config.hz)) for s in scenes for v in s.agent_ids[s.target_mask])
    assert got == expected and report.kept_windows == len(expected)
    assert report.scenes == len(scenes) < len(per_target) / 2
    for s, k in zip(scenes, keys):
        assert [key[1] for key in k] == s.agent_ids[s.target_mask].tolist()
        assert np.abs(s.x[s.target_mask, -1, 0]).max() <= neighbour_range + 1e-6  # the frame: the centre's
        centre = np.flatnonzero(np.all(np.abs(s.x[:, -1, :2]) < 1e-9, 1))
        assert len(centre) == 1 and s.target_mask[centre[0]]


def test_per_segment_scenes_need_every_lane_and_agent():
    with pytest.raises(ValueError, match="lateral_range and max_agents"):
        WindowConfig(scenes="per_segment", max_agents=10)
    with pytest.raises(ValueError, match="scenes must be one of"):
        WindowConfig(scenes="per_lane")
    with pytest.raises(ValueError, match="listed targets"):
        cut_windows(convoy_tracks(), WindowConfig(scenes="per_segment"), targets=np.array([[1, 40]]))


def test_a_radius_neighbourhood_is_a_disc_around_the_target(tmp_path):
    """neighbourhood='radius' keeps the agents of the road window within neighbour_range of the target (in the
    plane), for scenes without a road axis; the road window itself is a superset."""
    write_ngsim_raw(tmp_path / "c.txt", convoy_columns(n_vehicles=40, frames=160, spacing=4.0, lanes=3))
    tracks = read_ngsim(tmp_path / "c.txt")[0]
    road, road_keys, _ = cut_windows(tracks, WindowConfig(neighbour_range=6.0))
    disc, disc_keys, _ = cut_windows(tracks, WindowConfig(neighbour_range=6.0, neighbourhood="radius"))
    assert [k for k in road_keys] == [k for k in disc_keys]  # the same windows
    assert sum(s.num_agents for s in disc) < sum(s.num_agents for s in road)
    for r, d in zip(road, disc, strict=True):
        assert set(d.agent_ids) <= set(r.agent_ids)
        distance = np.hypot(r.x[:, -1, 0], r.x[:, -1, 1])  # in the target's frame, the target at the origin
        assert sorted(d.agent_ids.tolist()) == sorted(r.agent_ids[distance <= 6.0 + 1e-6].tolist())
    with pytest.raises(ValueError, match="neighbourhood must be one of"):
        WindowConfig(neighbourhood="square")
    with pytest.raises(ValueError, match="no road"):
        WindowConfig(neighbourhood="radius", scenes="per_segment")
