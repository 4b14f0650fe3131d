import json

import numpy as np
import pytest
import torch

from swift_pyg.data import NGSIM, AgentFrame, WindowConfig, write_ngsim_raw

from ..conftest import NGSIM_US101, convoy_columns, require


@pytest.fixture
def convoy_root(tmp_path):
    raw = tmp_path / "raw"
    raw.mkdir()
    for i in range(2):  # two recordings whose vehicle ids overlap
        write_ngsim_raw(raw / f"trajectories-{i}.txt", convoy_columns(n_vehicles=30, frames=200, spacing=6.0 + i))
    return tmp_path


def test_processes_caches_and_splits_by_vehicle(convoy_root):
    sets = {s: NGSIM(str(convoy_root), s, log=False) for s in ("train", "val", "test")}
    report = sets["train"].report
    assert report["kept_windows"] == sum(len(d) for d in sets.values())
    assert report["windows_per_split"] == {s: len(d) for s, d in sets.items()}
    targets = {s: {(d.location, int(d.agent_id[d.target_mask])) for d in ds} for s, ds in sets.items()}
    assert not targets["train"] & targets["val"] and not targets["train"] & targets["test"]
    assert not targets["val"] & targets["test"]
    assert len(set().union(*targets.values())) == 60  # 30 vehicles x 2 recordings
    processed = list((convoy_root / "processed").iterdir())
    assert len(processed) == 1 and json.loads((processed[0] / "report.json").read_text()) == report
    # Cached: a second instance does not process again; other settings get their own folder.
    mtime = (processed[0] / "train.pt").stat().st_mtime_ns
    again = NGSIM(str(convoy_root), "train", log=False)
    assert (processed[0] / "train.pt").stat().st_mtime_ns == mtime and len(again) == len(sets["train"])
    NGSIM(str(convoy_root), "train", config=WindowConfig(stride_sec=2.0), log=False)
    assert len(list((convoy_root / "processed").iterdir())) == 2


def test_transforms_apply_to_items(convoy_root):
    ds = NGSIM(str(convoy_root), "test", transform=AgentFrame(agent=0), log=False)
    d = ds[0]
    assert torch.allclose(d.x[0, -1, :2], torch.zeros(2), atol=1e-5)


@pytest.mark.reliability("side effects", "clear error")
def test_missing_raw_files_are_a_clear_error(tmp_path):
    with pytest.raises(FileNotFoundError, match=r"no raw files \(.txt, .csv\) in .*raw"):
        NGSIM(str(tmp_path), "train", log=False)
    with pytest.raises(ValueError, match="split must be one of"):
        NGSIM(str(tmp_path), "dev", log=False)


@pytest.mark.reliability("silent acceptance", "clear error")
def test_too_little_data_for_a_split_is_a_clear_error(tmp_path):
    (tmp_path / "raw").mkdir()
    write_ngsim_raw(tmp_path / "raw" / "tiny.txt", convoy_columns(n_vehicles=2, frames=200))
    with pytest.raises(ValueError, match=r"split '(val|test)' has no windows"):
        NGSIM(str(tmp_path), "train", log=False)
    from swift_pyg.cli import main  # the command line prints it as an error, not a traceback

    with pytest.raises(SystemExit, match=r"swift-pyg: error: NGSIM: split '(val|test)' has no windows"):
        main(["prepare", "ngsim", "--raw", str(tmp_path / "raw"), "--root", str(tmp_path / "cli")])


@pytest.mark.reliability("silent acceptance", "clear error")
def test_a_folder_named_like_a_raw_file_is_named(tmp_path):
    (tmp_path / "raw" / "sub.txt").mkdir(parents=True)
    with pytest.raises(ValueError, match=r"raw/sub.txt: a folder named like a raw file"):
        NGSIM(str(tmp_path), "train", log=False)


@pytest.mark.reliability("side effects", "clear error")
def test_a_missing_raw_folder_is_never_created(tmp_path):
    from swift_pyg.config import ConfigError, dataset_from_config, load_config

    config = load_config("ngsim", [f"data.raw={tmp_path / 'typo'}", f"data.root={tmp_path / 'data'}"])
    with pytest.raises(ConfigError, match=r"'data.raw': '.*typo' is not a folder"):
        dataset_from_config(config, "train")
    assert not (tmp_path / "typo").exists()


def test_real_us101(tmp_path):
    raw = require(NGSIM_US101)
    test = NGSIM(str(tmp_path), "test", raw_dir=str(raw), log=False)
    report = test.report
    assert report["recordings"] == 3 and report["vehicles"] == 370
    assert report["kept_windows"] + sum(report["dropped"].values()) == report["candidate_windows"]
    assert 0.15 < len(test) / report["kept_windows"] < 0.25
    d = test[0]
    assert d.x.shape[1:] == (16, 4) and d.y.shape[1:] == (25, 2) and int(d.target_mask.sum()) == 1
    # In the target frame the target drives along +x at a highway-like speed.
    speeds = torch.stack([t.x[t.target_mask][0, -1, 2] for t in test[:200]])
    assert 0 < float(speeds.median()) < 35
    agents = np.array([t.num_nodes for t in test[:500]])
    assert agents.max() > 3 and agents.min() >= 1


def test_all_windows_as_one_split(convoy_file):
    """split="all": every window of the folder (train, val and test in order), e.g. to evaluate on another set."""
    root = convoy_file.parent.parent
    parts = [NGSIM(str(root), split, log=False) for split in ("train", "val", "test")]
    everything = NGSIM(str(root), "all", log=False)
    assert len(everything) == sum(len(p) for p in parts)
    assert [d.scene_id for d in everything] == [d.scene_id for p in parts for d in p]
    with pytest.raises(ValueError, match="split must be one of"):
        NGSIM(str(root), "everything", log=False)


def test_the_base_dataset_needs_a_reader(tmp_path):
    from swift_pyg.data import TrackRecordingDataset

    with pytest.raises(TypeError, match="needs read"):
        TrackRecordingDataset(str(tmp_path), "train", log=False)
