"""CommonRoad scenarios: the real US-101 files beside the repository, the map, and bad input."""

import numpy as np
import pytest

from swift_pyg.data import CommonRoad, CommonRoadFormatError, WindowConfig, cut_windows, read_commonroad
from swift_pyg.data.commonroad_io import read_lanelets, resample_polyline

from ..conftest import SHARED_DATA, require

US101 = SHARED_DATA / "commonroad" / "US101"

SCENARIO = """<?xml version="1.0" ?>
<commonRoad benchmarkID="TEST-1" commonRoadVersion="2020a" timeStepSize="0.1">
  <lanelet id="1">
    <leftBound><point><x>0</x><y>3.5</y></point><point><x>60</x><y>3.5</y></point><point><x>120</x><y>4.0</y></point></leftBound>
    <rightBound><point><x>0</x><y>0</y></point><point><x>120</x><y>0.5</y></point></rightBound>
    <successor ref="2"/>
    <adjacentLeft ref="3" drivingDir="same"/>
  </lanelet>
{obstacles}
</commonRoad>
"""


def obstacle(oid, x0, speed, steps=81, drop_velocity_at=None):
    def state(t, tag):
        velocity = "" if t == drop_velocity_at else f"<velocity><exact>{speed}</exact></velocity>"
        return (
            f"<{tag}><position><point><x>{x0 + speed * t / 10}</x><y>1.75</y></point></position>"
            f"<orientation><exact>0.0</exact></orientation><time><exact>{t}</exact></time>{velocity}</{tag}>"
        )

    states = "".join(state(t, "state") for t in range(1, steps))
    return (
        f'<dynamicObstacle id="{oid}"><type>car</type>{state(0, "initialState")}'
        f"<trajectory>{states}</trajectory></dynamicObstacle>"
    )


def write(tmp_path, text, name="scenario.xml"):
    path = tmp_path / name
    path.write_text(text)
    return path


def test_a_scenario_becomes_tracks_scenes_and_lanes(tmp_path):
    path = write(
        tmp_path, SCENARIO.format(obstacles=obstacle(7, 0.0, 10.0, drop_velocity_at=20) + obstacle(8, 15.0, 12.0))
    )
    tracks = read_commonroad(path)
    assert tracks.hz == 10.0 and tracks.num_vehicles == 2 and tracks.lanes.shape == (1, 20, 2)
    assert np.isnan(tracks.vx).sum() == 1 and abs(tracks.road_heading) < 1e-9
    scenes, keys, report = cut_windows(tracks, WindowConfig())
    assert report.kept_windows == 2 and {k[1] for k in keys} == {7, 8}
    # the step without a velocity is in both scenes (each holds both vehicles): counted once per scene
    assert report.velocities_from_positions == 2 and report.unknown_velocity_steps == 0
    scene = scenes[0]
    target = int(np.flatnonzero(scene.target_mask)[0])
    assert np.allclose(scene.x[target, :, 2], [10.0 if scene.agent_ids[target] == 7 else 12.0] * 16)  # m/s
    assert scene.lane_pos.shape == (1, 20, 2) and scene.lane_mask.all()
    # lanes move with the scene: in the world frame they are the file's centerline again
    assert np.allclose(scene.to_world(scene.lane_pos), tracks.lanes)


def test_centerlines_lie_between_the_bounds(tmp_path):
    import xml.etree.ElementTree as ET

    lane = read_lanelets(ET.fromstring(SCENARIO.format(obstacles="")))[0]
    assert lane.successors == [2] and lane.adjacent_left == 3 and lane.adjacent_right is None
    left, right = resample_polyline(lane.left, 20), resample_polyline(lane.right, 20)
    assert np.allclose(lane.centerline, (left + right) / 2)
    assert ((lane.centerline[:, 1] < left[:, 1]) & (lane.centerline[:, 1] > right[:, 1])).all()
    assert np.allclose(
        np.linalg.norm(np.diff(lane.centerline, axis=0), axis=1),
        np.linalg.norm(np.diff(lane.centerline, axis=0), axis=1).mean(),
        rtol=0.02,
    )


@pytest.mark.reliability("silent acceptance", "clear error")
@pytest.mark.parametrize(
    "text, message",
    [
        (SCENARIO.format(obstacles=obstacle(1, 0, 10))[:-400], "not well-formed XML at line"),
        (SCENARIO.format(obstacles=obstacle(1, 0, 10)).replace('timeStepSize="0.1"', ""), "timeStepSize"),
        (SCENARIO.format(obstacles=obstacle(1, 0, 10)).replace("<x>0.0</x>", "<x>nan</x>", 1), "is nan"),
        (
            SCENARIO.format(obstacles=obstacle(1, 0, 10)).replace(
                "<orientation><exact>0.0</exact></orientation>", "", 1
            ),
            "dynamicObstacle 1, time step 0 has no <orientation><exact>",
        ),
        (SCENARIO.format(obstacles=""), "no dynamicObstacle"),
        ("<scenario/>", "not <commonRoad>"),
        (  # a state duplicated 50 m apart: the last used to win
            SCENARIO.format(obstacles=obstacle(1, 0, 10)).replace(
                "<trajectory>",
                "<trajectory><state><position><point><x>50</x><y>1.75</y></point></position><orientation>"
                "<exact>0.0</exact></orientation><time><exact>1</exact></time></state>",
                1,
            ),
            "dynamicObstacle 1 has two states at time step 1",
        ),
        (
            SCENARIO.format(obstacles=obstacle(1, 0, 10)).replace(
                "<time><exact>10</exact>", "<time><exact>10.5</exact>"
            ),
            r"dynamicObstacle 1, state: <time><exact> is 10.5, not a whole number",
        ),
        (
            SCENARIO.format(obstacles=obstacle("abc", 0, 10)),
            "dynamicObstacle id 'abc': the id is 'abc', not a whole number",
        ),
        (
            SCENARIO.format(obstacles=obstacle(1, 0, 10)).replace('<lanelet id="1">', "<lanelet>"),
            "lanelet None: its id is None",
        ),
    ],
)
def test_bad_files_are_named_with_the_problem(tmp_path, text, message):
    path = write(tmp_path, text)
    with pytest.raises(CommonRoadFormatError, match=message) as error:
        read_commonroad(path)
    assert str(path) in str(error.value)


def test_the_us101_scenarios(tmp_path):
    raw = require(US101)
    sets = {split: CommonRoad(str(tmp_path), split, raw_dir=str(raw), log=False) for split in ("train", "val", "test")}
    report = sets["test"].report
    assert report["recordings"] == 27 and len(report["per_recording"]) == 27
    assert sum(len(s) for s in sets.values()) == report["kept_windows"] > 500
    # six scenarios are shorter than 3 s + 5 s and give no window (counted, not hidden)
    assert sum(r["kept_windows"] > 0 for r in report["per_recording"].values()) == 21
    data = sets["test"][0]
    assert data.lane_pos.dim() == 3 and data.lane_pos.size(-1) == 2 and data.x.size(-1) == 4
    assert data.x_mask[:, -1].all() and (data.x[data.target_mask, -1, 2] > 0).all()  # driving along +x
    # lanelet relations: a lane graph in lane numbering, offset per scene when batched, read by the map encoder
    from torch_geometric.data import Batch
    from torch_geometric.loader import DataLoader

    from swift_pyg.models import SWIFT, SWIFTArchitecture, SWIFTConfig
    from swift_pyg.smallworld import SmallWorldGraph

    lanes = data.lane_pos.size(0)
    assert data.lane_edge_index.size(1) > 0 and data.lane_edge_index.max() < lanes
    pair = Batch.from_data_list([data, sets["test"][1]], follow_batch=["lane_pos"])
    second = pair.lane_edge_index[:, data.lane_edge_index.size(1) :]
    assert second.min() >= lanes and pair.lane_edge_index.max() < pair.lane_pos.size(0)
    batch = next(
        iter(
            DataLoader(
                [SmallWorldGraph(self_loops=False)(d) for d in sets["test"][:4]],
                batch_size=4,
                follow_batch=["lane_pos"],
            )
        )
    )
    model = SWIFT(SWIFTConfig(SWIFTArchitecture(hidden=16, heads=2, modes=2, use_map=True)))
    assert model.loss(batch, model(batch))["total"].isfinite()


def test_prepare_and_plot_from_the_command_line(tmp_path, capsys):
    from swift_pyg.cli import main

    raw = tmp_path / "raw"
    raw.mkdir()
    for i in range(4):
        write(
            raw,
            SCENARIO.format(obstacles="".join(obstacle(10 * i + k, 20.0 * k, 10.0 + k) for k in range(3))),
            f"scenario-{i}.xml",
        )
    main(["prepare", "commonroad", "--raw", str(raw), "--out", str(tmp_path / "root")])
    assert '"per_recording"' in capsys.readouterr().out
    main(
        [
            "plot",
            "--index",
            "0",
            "--split",
            "train",
            "--out",
            str(tmp_path / "scene.png"),
            "data.source=commonroad",
            f"data.raw={raw}",
            f"data.root={tmp_path / 'root2'}",
        ]
    )
    assert (tmp_path / "scene.png").stat().st_size > 10_000


def test_the_road_lanes_come_from_the_map():
    """Part of the counted density (Definitions 2-4): on the US-101 scenes the lanelet map gives the five main
    lanes and, where it runs, the auxiliary lane, at every window's target."""
    raw = require(US101)
    tracks = read_commonroad(sorted(raw.glob("*.xml"))[0])
    scenes, _, _ = cut_windows(tracks, WindowConfig(neighbour_range=100.0))
    assert {s.lane_count for s in scenes} <= {5, 6} and all(s.window_length == 200.0 for s in scenes)
