"""Reading and writing NGSIM trajectory files.

Two layouts are read, both in feet and at 10 Hz:

* the raw 18-column whitespace layout of the ``trajectories-*.txt`` files (US-101, I-80), one file per
  recording, rows in blocks per vehicle in time order;
* the data portal's CSV ("Next Generation Simulation Vehicle Trajectories") with a header row of 25
  columns ending in ``Location``. One file may hold several locations and recording periods; a recording
  is a (Location, start time) pair, the start time being ``Global_Time - 100 ms * Frame_ID``.

Errors name the file and line. Nothing is dropped: a row that cannot be read is an error.
"""

from __future__ import annotations

import csv
import io
import os
from pathlib import Path

import numpy as np

from .tracks import Tracks, leader_spacing

FEET = 0.3048
NGSIM_HZ = 10.0

RAW_COLUMNS = (
    "Vehicle_ID",
    "Frame_ID",
    "Total_Frames",
    "Global_Time",
    "Local_X",
    "Local_Y",
    "Global_X",
    "Global_Y",
    "v_Length",
    "v_Width",
    "v_Class",
    "v_Vel",
    "v_Acc",
    "Lane_ID",
    "Preceding",
    "Following",
    "Space_Headway",
    "Time_Headway",
)
PORTAL_COLUMNS = (
    "Vehicle_ID",
    "Frame_ID",
    "Total_Frames",
    "Global_Time",
    "Local_X",
    "Local_Y",
    "Global_X",
    "Global_Y",
    "v_length",
    "v_Width",
    "v_Class",
    "v_Vel",
    "v_Acc",
    "Lane_ID",
    "O_Zone",
    "D_Zone",
    "Int_ID",
    "Section_ID",
    "Direction",
    "Movement",
    "Preceding",
    "Following",
    "Space_Headway",
    "Time_Headway",
    "Location",
)
#: The columns the loader uses; each must be finite on every row.
USED_COLUMNS = ("Vehicle_ID", "Frame_ID", "Global_Time", "Local_X", "Local_Y", "Lane_ID")
#: The recorded spacing to the leader (front to front, feet; 0: no leader), read where a file has it.
SPACING_COLUMN = "Space_Headway"


class NGSIMFormatError(ValueError):
    """A file that is not valid NGSIM data; the message names the file and line."""


def read_ngsim(path: str | Path) -> list[Tracks]:
    """Read one NGSIM file of either layout into one :class:`Tracks` per recording (metres, 10 Hz)."""
    path = Path(path)
    try:
        text = path.read_text()
    except UnicodeDecodeError as err:
        raise NGSIMFormatError(f"{path}: not a text file ({err})") from None
    lines = text.splitlines()
    first = next((i for i, line in enumerate(lines) if line.strip()), None)
    if first is None:
        raise NGSIMFormatError(f"{path}: the file is empty")
    head = lines[first]
    if "vehicle_id" in head.lower():
        return _read_portal_csv(path, lines, first)
    if len(head.split()) == len(RAW_COLUMNS):
        return [_read_raw_txt(path, text, lines)]
    raise NGSIMFormatError(
        f"{path}:{first + 1}: unknown layout: expected {len(RAW_COLUMNS)} whitespace-separated numbers "
        f"(raw NGSIM .txt) or a header row naming {len(PORTAL_COLUMNS)} columns (data portal CSV), "
        f"got {head[:80]!r}"
    )


def _parse_numeric(path: Path, rows: list[list[str]], line_numbers: np.ndarray, names: tuple[str, ...]):
    """Parse string rows into a float64 table; a bad row is an error naming its line and column."""
    width = len(names)
    for row, lineno in zip(rows, line_numbers):
        if len(row) != width:
            raise NGSIMFormatError(f"{path}:{lineno}: expected {width} columns, found {len(row)}")
    try:
        table = np.array(rows, dtype=np.float64).reshape(len(rows), width)
    except ValueError:
        for row, lineno in zip(rows, line_numbers):
            for name, value in zip(names, row):
                try:
                    float(value)
                except ValueError:
                    raise NGSIMFormatError(f"{path}:{lineno}: column {name}: {value!r} is not a number") from None
        raise
    return table


def _check_finite(path: Path, table: np.ndarray, names: tuple[str, ...], line_numbers: np.ndarray):
    bad = ~np.isfinite(table)
    if bad.any():
        row, col = np.argwhere(bad)[0]
        raise NGSIMFormatError(
            f"{path}:{line_numbers[row]}: column {names[col]} is {table[row, col]} "
            f"({int(bad.sum())} non-finite value(s) in the file)"
        )


def _check_rows(path: Path, vehicle: np.ndarray, frame: np.ndarray, lines: np.ndarray, ordered: bool):
    """Duplicated (vehicle, frame) pairs are errors; with ``ordered`` (rows of a vehicle in time order, as
    in the raw files) so is a vehicle's frame going backwards (a negative frame gap)."""
    order = np.lexsort((frame, vehicle)) if not ordered else np.argsort(vehicle, kind="stable")
    v, f, ln = vehicle[order], frame[order], lines[order]
    same = v[1:] == v[:-1]
    bad = np.flatnonzero(same & (f[1:] <= f[:-1]))
    if len(bad):
        i = bad[0]
        kind = "duplicated" if f[i + 1] == f[i] else "negative frame gap:"
        a, b = sorted((ln[i], ln[i + 1]))
        raise NGSIMFormatError(
            f"{path}:{b}: {kind} Frame_ID {int(f[i + 1])} of Vehicle_ID {int(v[i])} "
            f"after Frame_ID {int(f[i])} (line {a})"
        )


def _tracks(
    name: str, path: Path, table: np.ndarray, names: tuple[str, ...], lines: np.ndarray, location: str = ""
) -> Tracks:
    col = {n.lower(): table[:, i] for i, n in enumerate(names)}
    spacing = col.get(SPACING_COLUMN.lower())
    if spacing is not None:
        where = lambda row: f"{path}:{lines[row]}: column {SPACING_COLUMN}"  # noqa: E731
        spacing = leader_spacing(spacing * FEET, where, NGSIMFormatError)
    return Tracks(
        name=name,
        vehicle_id=col["vehicle_id"].astype(np.int64),
        frame=col["frame_id"].astype(np.int64),
        x=col["local_x"] * FEET,
        y=col["local_y"] * FEET,
        lane=col["lane_id"].astype(np.int64),
        hz=NGSIM_HZ,
        source=str(path),
        line=lines,
        location=location,
        spacing=spacing,
    )


#: Columns of the raw layout in feet (or feet per second, per second squared); the rest are ids, counts, ms and s.
FEET_COLUMNS = ("Local_X", "Local_Y", "Global_X", "Global_Y", "v_Length", "v_Width", "v_Vel", "v_Acc", "Space_Headway")


def read_ngsim_columns(path: str | Path) -> dict[str, np.ndarray]:
    """Every column of a raw NGSIM ``.txt`` (the simulator writes them too) in SI units (m, m/s, m/s²), by
    the names of :data:`RAW_COLUMNS`; errors name the file and line."""
    path = Path(path)
    text = path.read_text()
    numbers, table = _raw_table(path, text, text.splitlines())
    _check_finite(path, table, RAW_COLUMNS, numbers)
    return {name: table[:, i] * (FEET if name in FEET_COLUMNS else 1.0) for i, name in enumerate(RAW_COLUMNS)}


def read_car_following(path: str | Path) -> dict[str, np.ndarray]:
    """The car-following observations of a raw NGSIM ``.txt``: ``spacing`` (front to front, m), ``speed``
    (m/s) and ``acceleration`` (m/s², the file's v_Acc) of every row with a leader (``Space_Headway > 0``),
    for :meth:`swift_pyg.flow.OptimalVelocityModel.fit`; ``rows`` counts all rows."""
    c = read_ngsim_columns(path)
    lead = c["Space_Headway"] > 0
    return {"spacing": c["Space_Headway"][lead], "speed": c["v_Vel"][lead], "acceleration": c["v_Acc"][lead],
            "rows": len(lead)}  # fmt: skip


def _raw_table(path: Path, text: str, lines: list[str]) -> tuple[np.ndarray, np.ndarray]:
    """Line numbers and the ``[R, 18]`` table of a raw NGSIM ``.txt``."""
    numbers = np.array([i + 1 for i, line in enumerate(lines) if line.strip()])
    try:  # numpy's C parser; on any problem the slow path below names the line
        table = np.loadtxt(io.StringIO(text), dtype=np.float64, ndmin=2)
        if table.shape != (len(numbers), len(RAW_COLUMNS)):
            raise ValueError
    except ValueError:
        table = _parse_numeric(path, [lines[i - 1].split() for i in numbers], numbers, RAW_COLUMNS)
    return numbers, table


def _read_raw_txt(path: Path, text: str, lines: list[str]) -> Tracks:
    numbers, table = _raw_table(path, text, lines)
    used = [RAW_COLUMNS.index(c) for c in USED_COLUMNS]
    _check_finite(path, table[:, used], USED_COLUMNS, numbers)
    _check_rows(path, table[:, 0], table[:, 1], numbers, ordered=True)
    return _tracks(path.stem, path, table, RAW_COLUMNS, numbers)


def _read_portal_csv(path: Path, lines: list[str], header_index: int) -> list[Tracks]:
    reader = csv.reader(io.StringIO("\n".join(lines[header_index:])))
    header = [h.strip() for h in next(reader)]
    known = {c.lower(): c for c in PORTAL_COLUMNS}
    unknown = [h for h in header if h.lower() not in known]
    if unknown:
        raise NGSIMFormatError(
            f"{path}:{header_index + 1}: unknown column(s) {unknown}; the portal layout has {list(PORTAL_COLUMNS)}"
        )
    missing = [c for c in USED_COLUMNS + ("Location",) if c.lower() not in {h.lower() for h in header}]
    if missing:
        raise NGSIMFormatError(f"{path}:{header_index + 1}: missing column(s) {missing}")
    rows = [row for row in reader]
    numbers = np.arange(header_index + 2, header_index + 2 + len(rows))
    keep = np.array([bool(row) and any(v.strip() for v in row) for row in rows], dtype=bool)
    rows, numbers = [row for row, k in zip(rows, keep) if k], numbers[keep]
    if not rows:
        raise NGSIMFormatError(f"{path}: the header is not followed by any data row")
    lowered = [h.lower() for h in header]
    read = USED_COLUMNS + ((SPACING_COLUMN,) if SPACING_COLUMN.lower() in lowered else ())
    index = [lowered.index(c.lower()) for c in read]
    for row, lineno in zip(rows, numbers):
        if len(row) != len(header):
            raise NGSIMFormatError(f"{path}:{lineno}: expected {len(header)} columns, found {len(row)}")
    table = _parse_numeric(path, [[row[i] for i in index] for row in rows], numbers, read)
    _check_finite(path, table, read, numbers)
    location = np.array([row[lowered.index("location")].strip() for row in rows])
    start = np.round(table[:, 2] - 100.0 * table[:, 1]).astype(np.int64)  # Global_Time (ms) - 100 ms * frame
    recordings = []
    for loc, t_start in sorted(set(zip(location.tolist(), start.tolist()))):
        sel = (location == loc) & (start == t_start)
        _check_rows(path, table[sel, 0], table[sel, 1], numbers[sel], ordered=False)
        recordings.append(_tracks(f"{loc}-{t_start}", path, table[sel], read, numbers[sel], loc))
    return recordings


def write_ngsim_raw(path: str | Path, columns: dict[str, np.ndarray]):
    """Write rows in the raw 18-column NGSIM layout (feet). ``columns`` maps names of
    :data:`RAW_COLUMNS` to arrays in SI units (m, m/s, m/s^2, s); missing columns are written as 0."""
    n = len(columns["Vehicle_ID"])
    unknown = set(columns) - set(RAW_COLUMNS)
    if unknown:
        raise KeyError(f"unknown NGSIM column(s) {sorted(unknown)}")
    table = np.zeros((n, len(RAW_COLUMNS)))
    order = np.lexsort((columns["Frame_ID"], columns["Vehicle_ID"]))  # vehicle blocks in time order
    for i, name in enumerate(RAW_COLUMNS):
        if name in columns:
            table[:, i] = np.asarray(columns[name], dtype=np.float64)[order] / (FEET if name in FEET_COLUMNS else 1.0)
    fmt = ["%d"] * 4 + ["%.3f"] * 4 + ["%.1f"] * 2 + ["%d"] + ["%.2f"] * 2 + ["%d"] * 3 + ["%.2f"] * 2
    path = Path(path)
    partial = path.with_name(path.name + ".partial")  # the file appears whole or not at all: a writer killed
    np.savetxt(partial, table, fmt=fmt, delimiter=" ")  # mid-way leaves no truncated file to be read as data
    os.replace(partial, path)
