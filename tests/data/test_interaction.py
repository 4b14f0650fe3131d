"""INTERACTION: small files written in the dataset's own formats (track CSV, Lanelet2 OSM map), its units, the
maps as lanes, the radius neighbourhood, and every kind of bad input as a clear error or a counted skip."""

import csv

import numpy as np
import pytest

from swift_pyg.config import dataset_from_config, load_config
from swift_pyg.data import Interaction, InteractionFormatError, read_interaction_tracks, read_lanelet2_map
from swift_pyg.data.interaction_io import TRACK_COLUMNS, utm_local

#: Degrees per metre near the maps' origin (0, 0): the dataset's own test map puts (1 m, 1 m) at these.
LAT_PER_M, LON_PER_M = 0.00000903483, 0.00000897435
SCENARIO = "DR_TEST_Roundabout"


def write_map(path, lanes=((1.0, 4.0), (4.0, 7.0)), length=101.0):
    """Straight lanelets along +x from x = 1 m, each between two lines of constant y (metres), sharing the
    line between them, as Lanelet2 writes them (nodes in lat / lon, ways, lanelet relations)."""
    ys = sorted({y for lane in lanes for y in lane})
    nodes, ways, relations = [], [], []
    for i, y in enumerate(ys):
        for j, x in enumerate((1.0, length)):
            nodes.append(f'<node id="{10 * i + j + 1}" lat="{y * LAT_PER_M:.12f}" lon="{x * LON_PER_M:.12f}"/>')
        ways.append(f'<way id="{100 + i}"><nd ref="{10 * i + 1}"/><nd ref="{10 * i + 2}"/></way>')
    for k, (right, left) in enumerate(lanes):
        relations.append(
            f'<relation id="{200 + k}"><member type="way" ref="{100 + ys.index(left)}" role="left"/>'
            f'<member type="way" ref="{100 + ys.index(right)}" role="right"/>'
            '<tag k="type" v="lanelet"/><tag k="subtype" v="road"/></relation>'
        )
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(
        '<?xml version="1.0"?>\n<osm version="0.6" generator="lanelet2">\n'
        + "\n".join(nodes + ways + relations)
        + "\n</osm>\n"
    )
    return path


def track_rows(cars=20, seconds=12.0, radius=24.0):
    """``cars`` cars around a roundabout of ``radius`` metres at 8 m/s, 10 Hz, every frame."""
    rows = []
    for car in range(1, cars + 1):
        for frame in range(1, int(seconds * 10) + 1):
            angle = 2 * np.pi * car / cars + 8.0 / radius * frame / 10
            x, y = 50 + radius * np.cos(angle), 4 + radius * np.sin(angle)
            vx, vy = -8.0 * np.sin(angle), 8.0 * np.cos(angle)
            rows.append([car, frame, frame * 100, "car", x, y, vx, vy, angle + np.pi / 2, 4.5, 1.8])
    return rows


def write_tracks(root, rows, header=TRACK_COLUMNS, name="vehicle_tracks_000.csv"):
    path = root / "recorded_trackfiles" / SCENARIO / name
    path.parent.mkdir(parents=True, exist_ok=True)
    with open(path, "w", newline="") as f:
        writer = csv.writer(f)
        writer.writerow(header)
        writer.writerows(rows)
    return path


@pytest.fixture
def raw(tmp_path):
    root = tmp_path / "interaction"
    write_map(root / "maps" / f"{SCENARIO}.osm")
    return root


def test_the_projection_matches_the_datasets_own_test_map():
    # the INTERACTION repository's .TestScenarioForScripts.osm puts its corners at (1, 1), (101, 1), (1, 7) m
    xy = utm_local([0.00000903483, 0.00000903484, 0.00006324382], [0.00000897435, 0.00090640957, 0.00000897435])
    assert np.allclose(xy, [[1, 1], [101, 1], [1, 7]], atol=1e-5)


def test_tracks_keep_metres_velocities_and_the_map(raw):
    tracks = read_interaction_tracks(write_tracks(raw, track_rows()))
    assert tracks.name == f"{SCENARIO}/vehicle_tracks_000" and tracks.location == SCENARIO and tracks.hz == 10.0
    assert tracks.num_vehicles == 20 and tracks.frame.min() == 1 and tracks.read_report == {}
    first = (tracks.vehicle_id == 20) & (tracks.frame == 1)
    angle = 8.0 / 24 / 10  # 8 m/s on the 24 m circle, one frame in
    assert np.allclose([tracks.x[first][0], tracks.y[first][0]], [50 + 24 * np.cos(angle), 4 + 24 * np.sin(angle)])
    assert np.allclose(np.hypot(tracks.vx, tracks.vy), 8.0)
    assert tracks.lanes.shape == (2, 20, 2)
    assert np.allclose(tracks.lanes[:, :, 1], [[2.5], [5.5]], atol=1e-4)  # centerlines halfway between bounds
    assert np.allclose(tracks.lanes[:, [0, -1], 0], [[1, 101], [1, 101]], atol=1e-4)
    assert sorted(map(tuple, tracks.lane_edges.T)) == [(0, 1), (1, 0)]  # neighbours sharing their middle line


def test_successors_follow_shared_end_nodes(tmp_path):
    path = tmp_path / "chain.osm"
    nodes = "".join(
        f'<node id="{i}" lat="{y * LAT_PER_M}" lon="{x * LON_PER_M}"/>'
        for i, (x, y) in enumerate([(0, 0), (50, 0), (100, 0), (0, 3), (50, 3), (100, 3)], start=1)
    )
    ways = '<way id="11"><nd ref="1"/><nd ref="2"/></way><way id="12"><nd ref="2"/><nd ref="3"/></way>'
    ways += '<way id="13"><nd ref="4"/><nd ref="5"/></way><way id="14"><nd ref="6"/><nd ref="5"/></way>'  # 14 backwards
    relations = "".join(
        f'<relation id="{r}"><member type="way" ref="{left}" role="left"/><member type="way" ref="{right}" '
        'role="right"/><tag k="type" v="lanelet"/></relation>'
        for r, left, right in ((21, 13, 11), (22, 14, 12))
    )
    path.write_text(f'<?xml version="1.0"?><osm version="0.6">{nodes}{ways}{relations}</osm>')
    lanes, edges = read_lanelet2_map(path)
    assert np.allclose(lanes[1, [0, -1]], [[50, 1.5], [100, 1.5]], atol=1e-4)  # the left bound turned round
    assert sorted(map(tuple, edges.T)) == [(0, 1)]  # lanelet 22 follows 21


def test_the_dataset_cuts_discs_around_each_target(raw, tmp_path):
    write_tracks(raw, track_rows())
    config = load_config(None, ["data.source=interaction", f"data.raw={raw}", f"data.root={tmp_path / 'ds'}"])
    data = dataset_from_config(config, "all", log=False)
    assert data[0].x.shape[1] == 11 and data[0].y.shape[1] == 30  # the interaction protocol: 10 Hz, 1 s, 3 s
    # every car of the 24 m roundabout lies within 50 m of every other: all 20 in every scene
    assert {int(d.num_nodes) for d in data} == {20} and data[0].lane_pos.shape == (2, 20, 2)
    near = load_config(None, ["data.source=interaction", f"data.raw={raw}", f"data.root={tmp_path / 'near'}",
                              "data.window.neighbour_range=30"])  # fmt: skip
    counts = {int(d.num_nodes) for d in dataset_from_config(near, "all", log=False)}
    assert max(counts) < 20  # a 30 m disc holds the nearer cars only (a chord of the 24 m circle reaches 48 m)


def test_what_the_reader_leaves_out_is_counted(raw, tmp_path):
    rows = [r for r in track_rows() if not (r[0] == 3 and 40 <= r[1] < 43)]  # car 3 unseen for 3 frames
    rows += [["P1", f, f * 100, "pedestrian/bicycle", 10.0, 10.0, 0.0, 0.0, "", "", ""] for f in range(1, 6)]
    tracks = read_interaction_tracks(write_tracks(raw, [[str(v) for v in r] for r in rows]))
    assert tracks.read_report == {
        "rows of pedestrian/bicycle (not vehicles), left out": 5,
        "frames missing inside tracks (masked)": 3,
    }
    assert tracks.num_vehicles == 20
    dataset = Interaction(str(tmp_path / "ds"), "train", raw_dir=str(raw), log=False)
    assert dataset.report["read"]["frames missing inside tracks (masked)"] == 3


@pytest.mark.reliability("stale caches", "counted skip")
def test_a_recording_without_its_map_is_counted(tmp_path):
    tracks = read_interaction_tracks(write_tracks(tmp_path / "nomap", track_rows(cars=2)))
    assert tracks.lanes is None and tracks.read_report == {"recordings without a map": 1}


def bad_rows(change):
    rows = [[str(v) for v in r] for r in track_rows(cars=2, seconds=1.0)]
    change(rows)
    return rows


@pytest.mark.reliability("windows and ranges", "clear error")
@pytest.mark.parametrize(
    "header, change, message",
    [
        (TRACK_COLUMNS[:-1], lambda r: [row.pop() for row in r], r"missing columns \['width'\]"),
        ((*TRACK_COLUMNS, "colour"), lambda r: [row.append("red") for row in r], r"unknown columns \['colour'\]"),
        (TRACK_COLUMNS, lambda r: r[3].pop(), "row 5: 10 fields, the header has 11"),
        (TRACK_COLUMNS, lambda r: r[4].__setitem__(4, "abc"), "row 6, column 'x': 'abc' is not a number"),
        (TRACK_COLUMNS, lambda r: r[2].__setitem__(6, "nan"), "row 4, column 'vx': 'nan' is not a finite number"),
        (TRACK_COLUMNS, lambda r: r[1].__setitem__(3, "tram"), "row 3, column 'agent_type': unknown agent type 'tram'"),
        (TRACK_COLUMNS, lambda r: r[2].__setitem__(2, "350"), "row 4, column 'timestamp_ms': 350 ms is off the"),
        (TRACK_COLUMNS, lambda r: r[2].__setitem__(2, "500"), "row 4: frame_id 3 and timestamp_ms 500 are out of step"),
        (TRACK_COLUMNS, lambda r: r.insert(1, list(r[1])), "track 1 has frame 2 twice"),
    ],
)
def test_bad_track_files_name_the_file_row_and_field(raw, header, change, message):
    path = write_tracks(raw, bad_rows(change), header)
    with pytest.raises(InteractionFormatError, match=message) as error:
        read_interaction_tracks(path)
    assert str(path) in str(error.value)


@pytest.mark.reliability("silent acceptance", "clear error")
@pytest.mark.parametrize(
    "text, message",
    [
        ('<?xml version="1.0"?><osm><node id="1" lat="0"', "not well-formed XML at line 1"),
        ('<?xml version="1.0"?><commonRoad/>', "root element is <commonRoad>, not <osm>"),
        ('<osm><node id="1" lat="x" lon="0"/></osm>', "node '1': needs a whole id and numeric lat and lon"),
        ('<osm><node id="1" lat="0" lon="0"/><way id="5"><nd ref="1"/><nd ref="2"/></way></osm>',
         r"way 5: refers to missing node\(s\) \[2\]"),
        ('<osm><node id="1" lat="0" lon="0"/><node id="2" lat="0" lon="0.001"/><way id="5"><nd ref="1"/>'
         '<nd ref="2"/></way><relation id="9"><member type="way" ref="5" role="left"/>'
         '<tag k="type" v="lanelet"/></relation></osm>', "lanelet relation 9: no member way with role 'right'"),
    ],
)  # fmt: skip
def test_bad_maps_name_the_file_and_element(tmp_path, text, message):
    path = tmp_path / "bad.osm"
    path.write_text(text)
    with pytest.raises(InteractionFormatError, match=message):
        read_lanelet2_map(path)


def test_the_centerlines_are_lanelet2s():
    """Where the lanelet2 package is installed, its own loader (UTM projector at the maps' origin) gives the same
    centerlines as the plain XML reader."""
    lanelet2 = pytest.importorskip("lanelet2")
    import tempfile
    from pathlib import Path

    from swift_pyg.data.commonroad_io import resample_polyline

    with tempfile.TemporaryDirectory() as folder:
        path = write_map(Path(folder) / "map.osm")
        ours, _ = read_lanelet2_map(path)
        projector = lanelet2.projection.UtmProjector(lanelet2.io.Origin(0.0, 0.0))
        theirs = [
            resample_polyline(np.array([[p.x, p.y] for p in lane.centerline]), ours.shape[1])
            for lane in sorted(lanelet2.io.load(str(path), projector).laneletLayer, key=lambda lane: lane.id)
        ]
    assert np.allclose(ours, np.stack(theirs), atol=0.01)
