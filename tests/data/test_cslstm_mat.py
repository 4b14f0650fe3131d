"""The CS-LSTM .mat layout: small TrainSet / ValSet / TestSet files written with scipy."""

import numpy as np
import pytest
import scipy.io

from swift_pyg.data import CSLSTMMat, MatFormatError, WindowConfig, cut_windows, read_cslstm_mat

FT = 0.3048


def write_set(path, n_vehicles=6, frames=150, speed_ft=49.2, first_frame=100):
    """One dataset id of vehicles driving along +y in 3 lanes (feet, 10 Hz), windows every second."""
    tracks = np.empty((1, n_vehicles), dtype=object)
    traj = []
    for v in range(n_vehicles):
        f = np.arange(first_frame, first_frame + frames)
        x = np.full(frames, 6.0 + 12.0 * (v % 3))
        y = 30.0 * v + speed_ft * (f - first_frame) / 10
        tracks[0, v] = np.stack((f, x, y, np.full(frames, v % 3 + 1)))
        for t in range(first_frame + 30, first_frame + frames - 50, 10):
            traj.append([1, v + 1, t, x[0], y[t - first_frame], v % 3 + 1, 1, 1] + [0] * 39)
    scipy.io.savemat(path, {"traj": np.asarray(traj, float), "tracks": tracks})
    return len(traj)


def test_the_listed_windows_become_scenes_in_metres(tmp_path):
    listed = write_set(tmp_path / "TestSet.mat")
    ((tracks, windows),) = read_cslstm_mat(tmp_path / "TestSet.mat")
    assert tracks.num_vehicles == 6 and len(windows) == listed and tracks.hz == 10.0
    assert np.allclose(tracks.x[tracks.vehicle_id == 2][0], 18.0 * FT)
    scenes, _, report = cut_windows(tracks, WindowConfig(), targets=windows)
    assert report.kept_windows == listed == len(scenes)
    s = scenes[0]
    t = int(np.flatnonzero(s.target_mask)[0])
    assert s.x[t, -1, 2] == pytest.approx(49.2 * FT, rel=1e-6)  # m/s along the road, in the target's frame
    # a listed frame off the 5 Hz grid is dropped and counted
    odd = windows.copy()
    odd[0, 1] += 1
    _, _, report = cut_windows(tracks, WindowConfig(), targets=odd)
    assert report.kept_windows == listed - 1 and report.dropped["listed window not observed on the 5 Hz grid"] == 1


def test_the_dataset_keeps_the_files_splits(tmp_path):
    raw = tmp_path / "raw"
    raw.mkdir()
    counts = {
        name: write_set(raw / f"{name}Set.mat", n_vehicles=n) for name, n in (("Train", 8), ("Val", 4), ("Test", 5))
    }
    sets = {s: CSLSTMMat(str(tmp_path), s, raw_dir=str(raw), log=False) for s in ("train", "val", "test")}
    assert [len(sets[s]) for s in ("train", "val", "test")] == [counts["Train"], counts["Val"], counts["Test"]]
    assert sets["test"].report["kept_windows"] == sum(counts.values())


def test_bad_files_and_a_wrong_units_flag(tmp_path):
    path = tmp_path / "TestSet.mat"
    write_set(path)
    with pytest.raises(MatFormatError, match="median speed .* wrong units flag"):
        read_cslstm_mat(path, units="metres", hz=100.0)  # feet read as metres at 100 Hz: 150 m/s
    with pytest.raises(ValueError, match="units must be one of"):
        read_cslstm_mat(path, units="furlongs")
    scipy.io.savemat(tmp_path / "other.mat", {"traj": np.zeros((2, 10))})
    with pytest.raises(MatFormatError, match=r"no variable\(s\) \['tracks'\]"):
        read_cslstm_mat(tmp_path / "other.mat")
    (tmp_path / "junk.mat").write_bytes(b"MATLAB 5.0 but not really")
    with pytest.raises(MatFormatError, match="junk.mat"):
        read_cslstm_mat(tmp_path / "junk.mat")


def write_v73(path, n_vehicles=4, frames=120):
    """The same layout as a MATLAB v7.3 file: HDF5 behind MATLAB's 512-byte header, column-major arrays,
    ``tracks`` a cell array of object references."""
    h5py = pytest.importorskip("h5py", reason="h5py is not installed (pip install 'swift_pyg[mat]')")
    traj = []
    with h5py.File(path, "w", userblock_size=512) as f:
        refs = np.empty((n_vehicles, 1), dtype=h5py.ref_dtype)  # MATLAB's {1, n} cell, transposed
        for v in range(n_vehicles):
            frame = np.arange(1, frames + 1)
            track = np.stack((frame, np.full(frames, 6.0 + 12 * v), 40.0 * v + 49.2 * (frame - 1) / 10))
            refs[v, 0] = f.create_dataset(f"#refs#/t{v}", data=track.T).ref
            traj += [[1, v + 1, t, 0, 0, 1, 1, 1] for t in range(40, frames - 50, 10)]
        f.create_dataset("tracks", data=refs)
        f.create_dataset("traj", data=np.asarray(traj, float).T)
    header = b"MATLAB 7.3 MAT-file, Platform: GLNXA64, Created on: Sun Dec 13 2026 HDF5 schema 1.00 ."
    with open(path, "r+b") as f:
        f.write(header.ljust(116) + b"\x00" * 8 + b"\x00\x02" + b"IM")
    return len(traj)


def test_matlab_v73_files_are_read_with_h5py(tmp_path):
    listed = write_v73(tmp_path / "TestSet.mat")
    ((tracks, windows),) = read_cslstm_mat(tmp_path / "TestSet.mat")
    assert tracks.num_vehicles == 4 and len(windows) == listed
    assert np.allclose(tracks.y[tracks.vehicle_id == 2][:2], [40.0 * FT, 44.92 * FT])
