"""highD: a small recording written in the exact column layout of the official CSV triplet."""

import csv

import numpy as np
import pytest

from swift_pyg.data import HighD, HighDFormatError, WindowConfig, cut_windows, read_highd

TRACKS = (
    "frame,id,x,y,width,height,xVelocity,yVelocity,xAcceleration,yAcceleration,frontSightDistance,"
    "backSightDistance,dhw,thw,ttc,precedingXVelocity,precedingId,followingId,leftPrecedingId,"
    "leftAlongsideId,leftFollowingId,rightPrecedingId,rightAlongsideId,rightFollowingId,laneId"
).split(",")
META = (
    "id,width,height,initialFrame,finalFrame,numFrames,class,drivingDirection,traveledDistance,minXVelocity,"
    "maxXVelocity,meanXVelocity,minDHW,minTHW,minTTC,numLaneChanges"
).split(",")
RECORDING = (
    "id,frameRate,locationId,speedLimit,month,weekDay,startTime,duration,totalDrivenDistance,"
    "totalDrivenTime,numVehicles,numCars,numTrucks,upperLaneMarkings,lowerLaneMarkings"
).split(",")
UPPER, LOWER = "8.5;12.3;16.1", "21.0;24.8;28.6"


def write_recording(folder, stem="01", frames=250, preceding=None):
    """Four cars, two per direction, 10 s at 25 Hz; upper lanes drive towards -x. ``preceding``: vehicle id ->
    the ``precedingId`` its rows give (else 0, none)."""
    preceding = preceding or {}
    at = TRACKS.index("precedingId") - 8
    cars = [(1, 2, 30.0, 23.0, 30.0), (2, 2, 60.0, 26.8, 28.0), (3, 1, 400.0, 10.5, -32.0), (4, 1, 370.0, 14.2, -30.0)]
    with open(folder / f"{stem}_tracks.csv", "w", newline="") as f:
        w = csv.writer(f)
        w.writerow(TRACKS)
        for frame in range(1, frames + 1):
            for vid, _direction, x0, yc, vx in cars:
                x = x0 + vx * (frame - 1) / 25
                lane = 2 if yc < 13 else 3 if yc < 17 else 5 if yc < 25 else 6
                others = [0] * 16
                others[at] = preceding.get(vid, 0)
                w.writerow([frame, vid, round(x - 2.25, 3), round(yc - 0.95, 3), 4.5, 1.9, vx, 0.0] + others + [lane])
    with open(folder / f"{stem}_tracksMeta.csv", "w", newline="") as f:
        w = csv.writer(f)
        w.writerow(META)
        for vid, direction, *_ in cars:
            w.writerow([vid, 4.5, 1.9, 1, frames, frames, "Car", direction] + [0] * 8)
    with open(folder / f"{stem}_recordingMeta.csv", "w", newline="") as f:
        w = csv.writer(f)
        w.writerow(RECORDING)
        w.writerow([1, 25, 2, 33.33, "09.2017", "Tue", "08:38", 10.0, 0, 0, 4, 4, 0, UPPER, LOWER])
    return folder / f"{stem}_tracks.csv"


def test_a_recording_becomes_two_directions_with_lanes(tmp_path):
    upper, lower = read_highd(write_recording(tmp_path))
    assert (upper.name, lower.name) == ("01-upper", "01-lower") and upper.hz == 25.0
    assert upper.road_heading == np.pi and lower.road_heading == 0.0
    assert np.allclose(lower.x[lower.vehicle_id == 1][:2], [30.0, 31.2]) and np.allclose(lower.y[:1], -23.0)
    assert upper.lanes.shape == (2, 20, 2) and np.allclose(upper.lanes[:, 0, 1], [-10.4, -14.2])
    scenes, keys, report = cut_windows(lower, WindowConfig())
    assert report.kept_windows > 0 and report.velocities_from_positions == 0
    scene = scenes[0]
    t = int(np.flatnonzero(scene.target_mask)[0])
    assert scene.x[t, -1, 2] == pytest.approx(30.0 if scene.agent_ids[t] == 1 else 28.0)  # +x in its own frame
    # upper direction: in the target's frame it drives along +x as well
    scenes, _, _ = cut_windows(upper, WindowConfig())
    t = int(np.flatnonzero(scenes[0].target_mask)[0])
    assert scenes[0].x[t, -1, 2] > 25 and np.allclose(scenes[0].to_world(scenes[0].lane_pos), upper.lanes)


def test_spacing_comes_from_the_preceding_vehicle_of_the_same_frame(tmp_path):
    # car 1 follows car 2 (30 m ahead at frame 1, closing at 2 m/s); car 4's preceding id is not in the file
    upper, lower = read_highd(write_recording(tmp_path, preceding={1: 2, 4: 99}))
    first = lower.spacing[(lower.vehicle_id == 1) & (lower.frame == 1)]
    last = lower.spacing[(lower.vehicle_id == 1) & (lower.frame == 250)]
    assert first == pytest.approx(30.0) and last == pytest.approx(30.0 - 2.0 * 249 / 25, abs=1e-3)
    assert np.isnan(lower.spacing[lower.vehicle_id == 2]).all(), "precedingId 0: no leader, no spacing"
    assert np.isnan(upper.spacing).all() and upper.read_report == {"preceding vehicle not in the frame": 250}
    assert lower.read_report == {}
    # the scenes carry their agents' mean recorded spacing at t0: car 1's alone (car 2 has no leader)
    scenes, _, _ = cut_windows(lower, WindowConfig())
    scene = scenes[0]
    t0 = scene.t0  # seconds after the first frame
    assert scene.recorded_spacing == pytest.approx(30.0 - 2.0 * t0, abs=1e-3)
    # a file without the column records no spacing: the labels count the density instead
    without = tmp_path / "without"
    without.mkdir()
    path = write_recording(without)
    lines = path.read_text().splitlines()
    drop = TRACKS.index("precedingId")
    path.write_text("\n".join(",".join(v for i, v in enumerate(line.split(",")) if i != drop) for line in lines))
    assert all(tracks.spacing is None for tracks in read_highd(path))


def test_the_dataset_reads_a_folder_of_recordings(tmp_path):
    raw = tmp_path / "raw"
    raw.mkdir()
    write_recording(raw, "01")
    write_recording(raw, "02")
    sets = {
        s: HighD(str(tmp_path), s, raw_dir=str(raw), log=False, fractions=(0.5, 0.25, 0.25))
        for s in ("train", "val", "test")
    }
    report = sets["train"].report
    assert report["recordings"] == 4 and set(report["per_recording"]) == {
        "01-upper",
        "01-lower",
        "02-upper",
        "02-lower",
    }
    assert sum(len(s) for s in sets.values()) == report["kept_windows"]
    assert sets["train"][0].lane_pos.shape[1:] == (20, 2)


@pytest.mark.reliability("windows and ranges", "clear error")
@pytest.mark.parametrize(
    "breaks, message",
    [
        (lambda p: p.with_name("01_tracksMeta.csv").unlink(), "01_tracksMeta.csv: missing"),
        (lambda p: p.write_text(p.read_text().replace("xVelocity", "xSpeed", 1)), r"missing columns \['xVelocity'\]"),
        (lambda p: p.write_text(p.read_text().replace("\n2,1,", "\n2,1,oops,", 1)), "row 6: 26 fields"),
        (lambda p: p.write_text(p.read_text().replace(",30.0,0.0,", ",nan,0.0,", 1)), "column 'xVelocity': nan"),
        (
            lambda p: p.with_name("01_recordingMeta.csv").write_text(
                p.with_name("01_recordingMeta.csv").read_text().replace(UPPER, "8.5;x")
            ),
            "upperLaneMarkings",
        ),
    ],
)
def test_bad_files_name_the_file_row_and_column(tmp_path, breaks, message):
    path = write_recording(tmp_path)
    breaks(path)
    with pytest.raises(HighDFormatError, match=message):
        read_highd(path)
