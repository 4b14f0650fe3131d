"""The ``.mat`` files of the classic CS-LSTM preprocessing (Deo & Trivedi, 2018), used for NGSIM, highD
and MoCAD by published code: ``TrainSet.mat`` / ``ValSet.mat`` / ``TestSet.mat``, each holding

* ``traj`` ``[W, 8 + grid]``: one row per window: dataset id, vehicle id, frame, local x, local y, lane,
  lateral and longitudinal manoeuvre, then the neighbour grid (vehicle ids);
* ``tracks`` ``{dataset id, vehicle id}``: a cell array of ``[>= 3, T]`` matrices whose rows are frame,
  local x, local y (lane, ...).

Read with scipy, or with h5py for MATLAB v7.3 files (extra ``mat``). Positions are in ``units`` (NGSIM's
files are in feet, highD's in metres); local y runs along the road. The windows come from ``traj``; each
window's neighbourhood is that of :func:`~swift_pyg.data.windows.cut_windows`.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from .ngsim_io import FEET
from .tracks import Tracks

UNITS = {"feet": FEET, "metres": 1.0, "meters": 1.0}
MAX_PLAUSIBLE_SPEED = 70.0  # m/s; median speeds above this mean the units flag is wrong


class MatFormatError(ValueError):
    """A ``.mat`` file that is not of the CS-LSTM layout; the message names the file and the variable."""


def _load(path: Path) -> tuple[np.ndarray, list[list[np.ndarray]]]:
    """``traj`` and ``tracks`` as numpy: ``tracks[ds][vehicle]`` ``[rows, T]``."""
    import scipy.io

    try:
        content = scipy.io.loadmat(path)
    except NotImplementedError:  # MATLAB v7.3: HDF5
        return _load_hdf5(path)
    except Exception as error:  # noqa: BLE001 - scipy raises ValueError, IndexError, MatReadError, ... on bad bytes
        raise MatFormatError(f"{path}: not a readable .mat file ({type(error).__name__}: {error})") from error
    missing = [k for k in ("traj", "tracks") if k not in content]
    if missing:
        raise MatFormatError(
            f"{path}: no variable(s) {missing} (has {sorted(k for k in content if not k.startswith('__'))})"
        )
    cells = content["tracks"]
    return np.asarray(content["traj"], dtype=float), [[np.asarray(c, dtype=float) for c in row] for row in cells]


def _load_hdf5(path: Path):
    try:
        import h5py
    except ImportError as error:
        raise MatFormatError(
            f"{path}: a MATLAB v7.3 file; reading it needs h5py (pip install 'swift_pyg[mat]')"
        ) from error
    with h5py.File(path, "r") as f:
        missing = [k for k in ("traj", "tracks") if k not in f]
        if missing:
            raise MatFormatError(f"{path}: no variable(s) {missing}")
        traj = np.asarray(f["traj"], dtype=float).T
        refs = np.asarray(f["tracks"]).T  # MATLAB is column-major
        tracks = [[np.asarray(f[r], dtype=float).T for r in row] for row in refs]
    return traj, tracks


def read_cslstm_mat(
    path: str | Path, units: str = "feet", hz: float = 10.0, road_heading: float = np.pi / 2
) -> list[tuple[Tracks, np.ndarray]]:
    """Per dataset id of the file: its :class:`~swift_pyg.data.tracks.Tracks` (metres) and the windows of
    ``traj`` as ``[W, 2]`` (vehicle id, frame)."""
    path = Path(path)
    if units not in UNITS:
        raise ValueError(f"units must be one of {sorted(UNITS)}, got {units!r}")
    traj, cells = _load(path)
    if traj.ndim != 2 or traj.shape[1] < 3:
        raise MatFormatError(
            f"{path}: 'traj' is {traj.shape}; the CS-LSTM layout has >= 3 columns (dataset id, vehicle id, frame, ...)"
        )
    if not np.isfinite(traj[:, :3]).all():
        row = int(np.flatnonzero(~np.isfinite(traj[:, :3]).all(1))[0])
        raise MatFormatError(f"{path}: 'traj' row {row + 1} has a non-finite dataset id, vehicle id or frame")
    out = []
    for ds, row in enumerate(cells, start=1):
        vid, frame, x, y = [], [], [], []
        for v, cell in enumerate(row, start=1):
            if cell.size == 0:
                continue
            if cell.ndim != 2 or cell.shape[0] < 3:
                raise MatFormatError(f"{path}: 'tracks'{{{ds},{v}}} is {cell.shape}; expected rows frame, x, y")
            if not np.isfinite(cell[:3]).all():
                raise MatFormatError(f"{path}: 'tracks'{{{ds},{v}}} holds NaN or inf")
            vid.append(np.full(cell.shape[1], v))
            frame.append(cell[0])
            x.append(cell[1] * UNITS[units])
            y.append(cell[2] * UNITS[units])
        if not vid:
            continue
        tracks = Tracks(
            f"{path.stem}-{ds}",
            np.concatenate(vid).astype(np.int64),
            np.concatenate(frame).astype(np.int64),
            np.concatenate(x),
            np.concatenate(y),
            np.zeros(sum(len(v) for v in vid), np.int64),
            hz,
            str(path),
            road_heading=road_heading,
            location=f"{path.stem} dataset {ds}",
        )
        _check_speeds(path, tracks, units)
        windows = traj[traj[:, 0] == ds][:, 1:3].astype(np.int64)
        out.append((tracks, windows))
    if not out:
        raise MatFormatError(f"{path}: 'tracks' holds no vehicle")
    return out


def _check_speeds(path: Path, tracks: Tracks, units: str) -> None:
    same = (np.diff(tracks.vehicle_id) == 0) & (np.diff(tracks.frame) == 1)
    if not same.any():
        return
    speed = np.hypot(np.diff(tracks.x), np.diff(tracks.y))[same] * tracks.hz
    median = float(np.median(speed))
    if median > MAX_PLAUSIBLE_SPEED:
        raise MatFormatError(
            f"{path}: median speed {median:.0f} m/s with units={units!r}; wrong units flag? "
            f"(NGSIM's files are in feet, highD's in metres)"
        )
