import numpy as np
import pytest
import torch
from torch_geometric.data import Batch

from swift_pyg.data import DATASETS, NGSIM, Scene, scene_to_data, write_ngsim_raw
from swift_pyg.flow import (
    REGIMES,
    SPACING_SOURCES,
    STAT_NAMES,
    FlowRegimeLabel,
    OptimalVelocityModel,
    classify_regime,
    data_statistics,
    scene_statistics,
    spacing_sources,
)
from swift_pyg.flow.report import regime_report

from ..conftest import NGSIM_US101, convoy_columns, require


def platoon(spacing: float, speed: float, lanes: int = 3, per_lane: int = 6, accel: float = 0.0, h: int = 16):
    """Agents on ``lanes`` lanes (3.7 m apart), ``spacing`` m apart at ``speed`` m/s, in the target frame."""
    xs = np.arange(per_lane) * spacing - spacing * (per_lane // 2)
    pos = np.array([(x, 3.7 * lane) for lane in range(lanes) for x in xs])
    n = len(pos)
    t = np.arange(-h + 1, 1) * 0.2
    speeds = speed + accel * t
    track = pos[:, None, :] + np.stack((speed * t + 0.5 * accel * t**2, 0 * t), -1)[None]
    vel = np.stack((np.broadcast_to(speeds, (n, h)), np.zeros((n, h))), -1)
    return Scene(
        x=np.concatenate((track, vel), -1),
        x_mask=np.ones((n, h), bool),
        agent_ids=np.arange(n),
        target_mask=np.arange(n) == 0,
        dt=0.2,
    )


def stats_of(*scenes):
    batch = Batch.from_data_list([scene_to_data(s) for s in scenes])
    return scene_statistics(batch.x, batch.x_mask, batch.batch, batch.dt)


def test_statistics_of_hand_made_scenes():
    s = stats_of(platoon(25.0, 12.0, accel=0.5), platoon(8.0, 2.0, lanes=2, per_lane=4))
    col = {name: s[:, i] for i, name in enumerate(STAT_NAMES)}
    assert col["mean_spacing"].tolist() == pytest.approx([25.0, 8.0], abs=1e-4)
    assert col["density"].tolist() == pytest.approx([40.0, 125.0], abs=1e-3)
    assert col["mean_speed"].tolist() == pytest.approx([12.0, 2.0], abs=1e-4)
    assert col["speed_std"].tolist() == pytest.approx([0.0, 0.0], abs=1e-4)
    assert col["time_headway"].tolist() == pytest.approx([25 / 12, 4.0], rel=1e-4)
    assert col["accel_std"].tolist() == pytest.approx([0.0, 0.0], abs=1e-3)
    assert col["agents"].tolist() == [18, 8] and col["lanes"].tolist() == [3, 2]


def test_open_road_when_no_two_agents_share_a_lane():
    s = stats_of(platoon(30.0, 20.0, lanes=3, per_lane=1))
    assert s[0, STAT_NAMES.index("mean_spacing")] == 200.0 and s[0, STAT_NAMES.index("lanes")] == 3


def test_labels_of_each_regime():
    model = OptimalVelocityModel()
    lo, hi = model.unstable_band()
    free, synchronized, congested = platoon(60.0, 14.0), platoon((lo + hi) / 2, 8.0), platoon(7.0, 0.5)
    assert classify_regime(stats_of(free, synchronized, congested), model).tolist() == [0, 1, 2]
    # Thresholds follow the model: a more sensitive driver population stabilises the middle scene.
    assert classify_regime(stats_of(synchronized), OptimalVelocityModel(a=3.0)).tolist() == [2]


def test_flow_regime_label_in_a_dataset(tmp_path):
    (tmp_path / "raw").mkdir()
    write_ngsim_raw(tmp_path / "raw" / "convoy.txt", convoy_columns(n_vehicles=30, frames=160, spacing=5.0, lanes=1))
    ds = NGSIM(str(tmp_path), "train", pre_transform=FlowRegimeLabel(), log=False)
    d = max(ds, key=lambda data: data.num_nodes)  # a window inside the convoy
    assert d.regime.shape == (1,) and d.flow_stats.shape == (1, len(STAT_NAMES))
    # 30 vehicles 5 m apart in one lane: the density counted over the window (agents per lane-km) gives s0 = 5 m
    # up to the window's ends: congested.
    assert d.lane_count.item() == 1 and d.window_length.item() == pytest.approx(2 * 90 * 0.3048)
    s0 = d.flow_stats[0, STAT_NAMES.index("mean_spacing")]
    assert d.regime.item() == 2 and s0 == pytest.approx(d.window_length.item() / d.num_nodes) and 4.5 < s0 < 5.5
    batch = Batch.from_data_list([ds[0], ds[1]])
    assert batch.regime.shape == (2,) and batch.flow_stats.shape == (2, len(STAT_NAMES))


def test_a_recordings_own_spacing_labels_the_regime_where_it_misses_vehicles(tmp_path):
    """A convoy 5 m apart of which the file holds every third vehicle (as the US-101 file holds a fraction of the
    road's): counting the file's vehicles says 15 m, each recorded vehicle's Space_Headway says 5 m."""
    cols = convoy_columns(n_vehicles=30, frames=160, spacing=5.0, lanes=1)
    kept = (cols["Vehicle_ID"] - 1) % 3 == 0
    cols = {name: values[kept] for name, values in cols.items()}
    cols["Space_Headway"] = np.where(cols["Vehicle_ID"] == 28, 0.0, 5.0)  # the front vehicle has no leader
    (tmp_path / "raw").mkdir()
    write_ngsim_raw(tmp_path / "raw" / "convoy.txt", cols)
    ds = NGSIM(str(tmp_path), "all", pre_transform=FlowRegimeLabel(), log=False)
    d = max(ds, key=lambda data: data.num_nodes)
    spacing = STAT_NAMES.index("mean_spacing")
    assert d.recorded_spacing.item() == pytest.approx(5.0, abs=0.01)
    assert d.flow_stats[0, spacing] == pytest.approx(5.0, abs=0.01) and d.regime.item() == 2
    assert spacing_sources(d).tolist() == [SPACING_SOURCES.index("recorded")]
    counted = d.clone()
    del counted.recorded_spacing
    assert data_statistics(counted)[0, spacing] > 2.5 * 5.0  # the counted density: about three times too sparse
    assert spacing_sources(counted).tolist() == [SPACING_SOURCES.index("counted")]
    # a scene none of whose agents has a leader at t0 counts its density; a hand-made one takes the lane gaps
    batch = Batch.from_data_list([d, d.clone()])
    batch.recorded_spacing[1] = float("nan")
    assert spacing_sources(batch).tolist() == [SPACING_SOURCES.index(k) for k in ("recorded", "counted")]
    assert data_statistics(batch)[1, spacing] == data_statistics(counted)[0, spacing]
    assert spacing_sources(scene_to_data(platoon(25.0, 12.0))).tolist() == [SPACING_SOURCES.index("lane gaps")]


def test_regime_report():
    scenes = [
        scene_to_data(s) for s in (platoon(60.0, 14.0), platoon(17.0, 8.0), platoon(7.0, 0.5), platoon(80.0, 20.0))
    ]
    for d, loc in zip(scenes, "aabb", strict=True):
        d.location = loc
    report = regime_report(scenes, title="unit", progress=False)
    result = report.result
    overall = result["groups"]["overall"]
    assert (overall["free_share"], overall["synchronized_share"], overall["congested_share"]) == (0.5, 0.25, 0.25)
    assert result["groups"]["location a"]["scenes"] == 2
    assert report.stats.shape == (4, len(STAT_NAMES)) and report.regimes.tolist().count(0) == 2
    assert "| overall | 4 | 50.00 %" in report.table
    assert result["groups"]["overall"]["spacing_source_shares"] == {"lane gaps": 1.0}
    assert "lane gaps 100 %" in report.table


def test_the_density_is_counted_over_the_window_not_from_same_lane_gaps():
    """Definitions 2-4 classify by s0 = 1 / k with k the density: three agents on three lanes of a 3-lane,
    60 m window have k = 3 / (3 x 0.06 km) and s0 = 60 m (the same-lane gap rule had none and said 200 m)."""
    x = torch.zeros(3, 2, 4)
    x[:, :, 1] = torch.tensor([0.0, 3.7, 7.4])[:, None]  # one agent per lane
    x[:, :, 2] = 20.0
    mask = torch.ones(3, 2, dtype=torch.bool)
    counted = scene_statistics(x, mask, window_length=torch.tensor([60.0]), lane_count=torch.tensor([3.0]))
    assert counted[0, STAT_NAMES.index("mean_spacing")] == pytest.approx(60.0)
    assert counted[0, STAT_NAMES.index("density")] == pytest.approx(1000 / 60.0)
    assert counted[0, STAT_NAMES.index("lanes")] == 3
    assert scene_statistics(x, mask)[0, STAT_NAMES.index("mean_spacing")] == 200.0  # the fallback without a window


def test_windows_count_the_roads_lanes(tmp_path):
    (tmp_path / "raw").mkdir()
    write_ngsim_raw(tmp_path / "raw" / "convoy.txt", convoy_columns(n_vehicles=30, frames=160, spacing=5.0, lanes=3))
    ds = NGSIM(str(tmp_path), "train", log=False)
    assert {int(d.lane_count) for d in ds} <= {1, 2, 3} and max(int(d.lane_count) for d in ds) == 3


def test_the_labels_of_many_scenes_at_once_are_those_of_one_at_a_time(tmp_path):
    path = tmp_path / "raw" / "trajectories-convoy.txt"
    path.parent.mkdir()
    write_ngsim_raw(path, convoy_columns(n_vehicles=30, frames=300))
    windowed = [d.clone() for d in NGSIM(str(tmp_path), "train", log=False)]  # counted density (window fields)
    hand_made = [scene_to_data(platoon(s, v, accel=a)) for s, v, a in ((25.0, 12.0, 0.5), (8.0, 2.0, 0.0), (40, 30, 1))]
    label = FlowRegimeLabel()
    for scenes in (windowed, hand_made):  # lane gaps where a scene has no window
        one = [label(d.clone()) for d in scenes]
        many = label.apply_batched([d.clone() for d in scenes], batch_size=2)
        for a, b in zip(one, many, strict=True):
            assert torch.equal(a.flow_stats, b.flow_stats) and torch.equal(a.regime, b.regime)


def test_the_label_transforms_repr_holds_every_setting():
    """A pre-transform's repr keys the dataset cache: another lane width is another cache."""
    from swift_pyg.flow import FlowRegimeLabel

    assert repr(FlowRegimeLabel(lane_width=3.0)) != repr(FlowRegimeLabel()) and "lane_width=3.0" in repr(
        FlowRegimeLabel(lane_width=3.0)
    )


def test_the_us101_files_scenes_take_their_recorded_spacing(tmp_path):
    """The US-101 file misses most of the road's vehicles: its Space_Headway, not its count, sets s0."""
    folder = require(NGSIM_US101)
    (tmp_path / "raw").mkdir()
    (tmp_path / "raw" / "us101.txt").symlink_to(folder / "trajectories-0820am-0835am.txt")
    ds = NGSIM(str(tmp_path), "all", log=False)
    batch = Batch.from_data_list(list(ds))
    sources = spacing_sources(batch)
    assert (sources == SPACING_SOURCES.index("recorded")).float().mean() > 0.9
    recorded = data_statistics(batch)
    del batch.recorded_spacing
    counted = data_statistics(batch)
    spacing = STAT_NAMES.index("mean_spacing")
    assert recorded[:, spacing].median() < 0.5 * counted[:, spacing].median()
    ovm = OptimalVelocityModel.named(DATASETS["ngsim"].regime_ovm)
    free = REGIMES.index("free")
    assert (classify_regime(counted, ovm) == free).float().mean() > 0.8  # counting: nearly all free
    assert (classify_regime(recorded, ovm) == free).float().mean() < 0.1  # at 5.6 m/s: hardly any free
