import csv
import re

import numpy as np
import pytest

from swift_pyg.data import NGSIMFormatError, read_ngsim, write_ngsim_raw
from swift_pyg.data.ngsim_io import FEET, PORTAL_COLUMNS, RAW_COLUMNS

from ..conftest import NGSIM_US101, convoy_columns, require


def test_raw_layout_roundtrip_in_metres(convoy_file):
    (tracks,) = read_ngsim(convoy_file)
    cols = convoy_columns()
    assert tracks.name == "trajectories-convoy" and tracks.hz == 10.0
    assert len(tracks) == len(cols["Vehicle_ID"]) and tracks.num_vehicles == 12
    order = np.lexsort((cols["Frame_ID"], cols["Vehicle_ID"]))
    assert np.allclose(tracks.y, cols["Local_Y"][order], atol=1e-3 * FEET)
    assert np.array_equal(tracks.frame, cols["Frame_ID"][order])
    assert np.array_equal(tracks.lane, cols["Lane_ID"][order])


def write_portal_csv(path, recordings):
    """The portal layout, rows shuffled; ``recordings`` is a list of (location, columns)."""
    with open(path, "w", newline="") as f:
        w = csv.writer(f)
        w.writerow(PORTAL_COLUMNS)
        for location, cols in recordings:
            for i in np.random.default_rng(0).permutation(len(cols["Vehicle_ID"])):  # the portal is unordered
                row = {c: 0 for c in PORTAL_COLUMNS}
                row.update(
                    Vehicle_ID=int(cols["Vehicle_ID"][i]),
                    Frame_ID=int(cols["Frame_ID"][i]),
                    Global_Time=int(cols["Global_Time"][i]),
                    Local_X=cols["Local_X"][i] / FEET,
                    Local_Y=cols["Local_Y"][i] / FEET,
                    Lane_ID=int(cols["Lane_ID"][i]),
                    Space_Headway=cols["Space_Headway"][i] / FEET if "Space_Headway" in cols else 0,
                    Location=location,
                    O_Zone="",
                )
                w.writerow([row[c] for c in PORTAL_COLUMNS])


def test_the_recorded_spacing_is_read_in_metres_and_zero_means_no_leader(tmp_path):
    rows = raw_lines()
    rows[0][16], rows[1][16] = "0", "65.6"  # no leader; a leader 65.6 ft (20 m) ahead
    (tracks,) = read_ngsim(write_rows(tmp_path / "t.txt", rows))
    assert np.isnan(tracks.spacing[0]) and tracks.spacing[1] == pytest.approx(65.6 * FEET)
    path = tmp_path / "portal.csv"
    cols = convoy_columns(n_vehicles=2, frames=5)
    cols["Space_Headway"] = np.where(cols["Vehicle_ID"] == 1, 0.0, 15.0)
    write_portal_csv(path, [("us-101", cols)])
    (portal,) = read_ngsim(path)
    assert np.isnan(portal.spacing[portal.vehicle_id == 1]).all()
    assert np.allclose(portal.spacing[portal.vehicle_id != 1], 15.0)


def test_portal_csv_layout_splits_locations_and_periods(tmp_path):
    a = convoy_columns(n_vehicles=4, frames=30)
    b = convoy_columns(n_vehicles=3, frames=20)
    b["Global_Time"] = b["Global_Time"] + 3_600_000  # a later recording period at the same location
    path = tmp_path / "portal.csv"
    write_portal_csv(path, [("us-101", a), ("i-80", convoy_columns(n_vehicles=2, frames=10)), ("us-101", b)])
    recordings = read_ngsim(path)
    assert [r.location for r in recordings] == ["i-80", "us-101", "us-101"]
    sizes = sorted(len(r) for r in recordings)
    assert sizes == [20, 3 * 20, 4 * 30]
    us = [r for r in recordings if r.name.startswith("us") and len(r) == 120][0]
    order = np.lexsort((a["Frame_ID"], a["Vehicle_ID"]))
    assert np.allclose(us.y, a["Local_Y"][order], atol=1e-6)
    assert np.all(np.diff(us.frame)[np.diff(us.vehicle_id) == 0] == 1)  # sorted despite the unordered file


def raw_lines(n=3):
    cols = convoy_columns(n_vehicles=1, frames=n)
    path_rows = []
    for i in range(n):
        row = ["0"] * len(RAW_COLUMNS)
        row[0], row[1], row[3] = "1", str(int(cols["Frame_ID"][i])), str(int(cols["Global_Time"][i]))
        row[4], row[5], row[13] = "6.0", f"{cols['Local_Y'][i] / FEET:.3f}", "1"
        path_rows.append(row)
    return path_rows


def write_rows(path, rows):
    path.write_text("\n".join(" ".join(r) for r in rows) + "\n")
    return path


@pytest.mark.reliability("windows and ranges", "clear error")
@pytest.mark.parametrize(
    "edit, message",
    [
        (lambda rows: rows[1].pop(), r":2: expected 18 columns, found 17"),
        (lambda rows: rows[2].__setitem__(5, "abc"), r":3: column Local_Y: 'abc' is not a number"),
        (lambda rows: rows[1].__setitem__(4, "nan"), r":2: column Local_X is nan"),
        (lambda rows: rows[0].__setitem__(5, "inf"), r":1: column Local_Y is inf"),
        (
            lambda rows: rows[2].__setitem__(1, rows[1][1]),
            r":3: duplicated Frame_ID 2 of Vehicle_ID 1 after Frame_ID 2 \(line 2\)",
        ),
        (
            lambda rows: rows[2].__setitem__(1, "0"),
            r":3: negative frame gap: Frame_ID 0 of Vehicle_ID 1 after Frame_ID 2",
        ),
        (
            lambda rows: rows[1].__setitem__(16, "-10"),
            r":2: column Space_Headway: spacing to the leader -3.048 m is not a distance >= 0",
        ),
        (lambda rows: rows[2].__setitem__(16, "nan"), r":3: column Space_Headway: spacing to the leader nan m"),
    ],
)
def test_bad_raw_rows_name_file_line_and_field(tmp_path, edit, message):
    rows = raw_lines()
    edit(rows)
    path = write_rows(tmp_path / "bad.txt", rows)
    with pytest.raises(NGSIMFormatError, match=str(path) + message):
        read_ngsim(path)


@pytest.mark.reliability("windows and ranges", "clear error")
def test_unknown_layouts_empty_and_binary_files(tmp_path):
    with pytest.raises(NGSIMFormatError, match="unknown layout"):
        read_ngsim(write_rows(tmp_path / "short.txt", [["1", "2", "3"]]))
    empty = tmp_path / "empty.txt"
    empty.write_text("\n\n")
    with pytest.raises(NGSIMFormatError, match="empty"):
        read_ngsim(empty)
    binary = tmp_path / "corrupt.txt"
    binary.write_bytes(b"\x89PNG\r\n\x1a\n\xff\xfe\x00")
    with pytest.raises(NGSIMFormatError, match="not a text file"):
        read_ngsim(binary)


def test_portal_csv_column_errors(tmp_path):
    path = tmp_path / "p.csv"
    path.write_text(",".join(PORTAL_COLUMNS + ("Weather",)) + "\n")
    with pytest.raises(NGSIMFormatError, match=r":1: unknown column\(s\) \['Weather'\]"):
        read_ngsim(path)
    path.write_text(",".join(c for c in PORTAL_COLUMNS if c != "Local_Y") + "\n")
    with pytest.raises(NGSIMFormatError, match=r"missing column\(s\) \['Local_Y'\]"):
        read_ngsim(path)
    path.write_text(",".join(PORTAL_COLUMNS) + "\n")
    with pytest.raises(NGSIMFormatError, match="not followed by any data row"):
        read_ngsim(path)
    row = ["1"] * (len(PORTAL_COLUMNS) - 1) + ["us-101"]
    path.write_text(",".join(PORTAL_COLUMNS) + "\n" + ",".join(row) + "\n" + ",".join(row[:-2] + ["us-101"]) + "\n")
    with pytest.raises(NGSIMFormatError, match=":3: expected 25 columns, found 24"):
        read_ngsim(path)


def test_writer_rejects_unknown_columns(tmp_path):
    with pytest.raises(KeyError, match="Speed"):
        write_ngsim_raw(tmp_path / "x.txt", {"Vehicle_ID": np.ones(2), "Frame_ID": np.arange(2), "Speed": np.ones(2)})


def test_reads_real_us101():
    folder = require(NGSIM_US101)
    (tracks,) = read_ngsim(folder / "trajectories-0820am-0835am.txt")
    assert len(tracks) == 10811
    assert 0 < tracks.x.max() < 30 and tracks.y.max() == pytest.approx(640, abs=10)  # metres: 2100 ft section
    assert set(np.unique(tracks.lane)) <= set(range(1, 9))


def test_a_writer_killed_mid_way_leaves_no_truncated_file(tmp_path, monkeypatch):
    """Raw files appear whole or not at all: a simulation killed while writing must not leave a shorter file
    that the datasets would then read as complete (it happened: a killed run's synchronized.txt was 65 %)."""
    from swift_pyg.data import ngsim_io

    def killed(path, table, **kwargs):
        with open(path, "w") as f:
            f.write("1 1 2 3\n")  # part of the rows, then the process dies
        raise KeyboardInterrupt

    monkeypatch.setattr(ngsim_io.np, "savetxt", killed)
    columns = {"Vehicle_ID": np.array([1]), "Frame_ID": np.array([1])}
    with pytest.raises(KeyboardInterrupt):
        ngsim_io.write_ngsim_raw(tmp_path / "run.txt", columns)
    assert not (tmp_path / "run.txt").exists()


@pytest.mark.reliability("windows and ranges", "clear error")
@pytest.mark.parametrize(
    "column, value, message",
    [
        (5, "1e15", r", line \d+: y = 3\.048e\+14 m lies outside \+-100000 m"),  # Local_Y in feet
        (1, "900000000", r", line \d+: frame 900000000 lies 25000 h after the first"),  # Frame_ID at 10 Hz
    ],
)
def test_rows_outside_physical_ranges_name_file_and_line(tmp_path, column, value, message):
    """A wild coordinate (it widened scenes through the search key's precision) or frame id (its grid took
    gigabytes) is an error naming the file and line, before any window is cut."""
    rows = raw_lines()
    rows[-1][column] = value  # the last row of its vehicle: no frame gap follows it
    path = write_rows(tmp_path / "wild.txt", rows)
    with pytest.raises(ValueError, match=re.escape(str(path)) + message):
        read_ngsim(path)
