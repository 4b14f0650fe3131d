"""Shared fixtures: synthetic NGSIM recordings, the real data beside the repository, the fused kernels, and a tiny
simulated dataset and configuration shared by the training tests (built once per session)."""

import os
import shutil
import tempfile
from pathlib import Path

import numpy as np
import pytest
import torch

from swift_pyg.config import dataset_from_config, load_config
from swift_pyg.config.resolve import DATA_HOME_VARIABLE
from swift_pyg.data import write_ngsim_raw
from swift_pyg.kernels import load as load_kernel

REPO = Path(__file__).resolve().parents[1]
SHARED_DATA = REPO.parent / "shared" / "data"
NGSIM_US101 = SHARED_DATA / "ngsim" / "us101"


def pytest_configure(config):
    """The default dataset folder (``data.root`` unset) in a temporary folder of the session, never the user's
    cache; under pytest-xdist, one process per core: one thread in each (and in what it starts), so that the
    workers do not stall each other's parallel regions."""
    os.environ.setdefault(DATA_HOME_VARIABLE, tempfile.mkdtemp(prefix="swift_pyg_data_"))
    config.addinivalue_line(
        "markers",
        "reliability(group, outcome): a bad-input or fault case of benchmarks/reliability.py, by group, and what "
        "the package does with it (clear error, counted skip, handled)",
    )
    if os.environ.get("PYTEST_XDIST_WORKER"):
        os.environ["OMP_NUM_THREADS"] = "1"
        torch.set_num_threads(1)


#: The test files that take longest (about 10 s or more each: a ``--durations=0`` run summed per file), longest
#: first: they start first, so that no worker is left running one of them alone at the end (``--dist loadfile``
#: keeps a file whole; ``make test`` passes ``--no-loadscope-reorder``, without which pytest-xdist orders the files
#: by their number of tests instead).
LONGEST_FIRST = ("train/test_fit.py", "test_readme.py", "experiments/test_runner.py", "test_cli.py",
                 "sim/test_human_calibration.py", "sim/test_calibration.py", "sim/test_simulator.py",
                 "nn/test_graph_learner.py", "flow/test_ovm.py", "models/test_swift.py", "data/test_calibration.py",
                 "workflows/test_commands.py", "experiments/test_summaries.py", "benchmarks/test_reliability.py",
                 "data/test_ngsim.py", "benchmarks/test_realism.py", "benchmarks/test_demo_seeds.py")  # fmt: skip


def pytest_collection_modifyitems(session, config, items):
    rank = {name: i for i, name in enumerate(LONGEST_FIRST)}

    def order(item):
        path = Path(str(item.fspath)).relative_to(REPO / "tests").as_posix()
        return rank.get(path, len(rank))

    items.sort(key=order)  # stable: the rest keeps its order


def kernels_or_skip():
    """Skip where the fused CPU kernels cannot be built (no C++ compiler, or ``SWIFT_PYG_CPU_KERNEL=0``); fail
    where a compiler is present and the build failed, so that a broken build never passes as skipped tests."""
    if load_kernel() is not None:
        return
    if os.environ.get("SWIFT_PYG_CPU_KERNEL", "1") == "0":
        pytest.skip("the fused CPU kernels are disabled (SWIFT_PYG_CPU_KERNEL=0)")
    compiler = os.environ.get("CXX", "c++")
    if shutil.which(compiler) or shutil.which("g++"):
        pytest.fail(
            f"a C++ compiler ({compiler}) is present but the fused CPU kernels failed to build (see the "
            "RuntimeWarning of swift_pyg.kernels.load)"
        )
    pytest.skip("no C++ compiler here: the fused CPU kernels cannot be built")


@pytest.fixture
def kernels_built():
    kernels_or_skip()


requires_kernel = pytest.mark.usefixtures("kernels_built")
kernel_or_not = pytest.mark.parametrize("kernel", [True, False], ids=["fused kernels", "PyTorch"])


def use_kernels(kernel: bool, monkeypatch):
    """Run a test with the fused CPU kernels (see :func:`kernels_or_skip`) or with PyTorch operations."""
    if kernel:
        kernels_or_skip()
    monkeypatch.setattr("swift_pyg.kernels.available", lambda tensor, reduced_precision=False: kernel)


def require(path: Path) -> Path:
    """Skip (saying why) where a real-data folder is not beside the repository."""
    if not path.is_dir():
        pytest.skip(f"real data not found at {path} (it lives in ../shared/data beside the repository)")
    return path


def convoy_columns(n_vehicles=12, frames=150, speed=10.0, spacing=8.0, lanes=3, first_frame=1, lateral_speed=0.0):
    """NGSIM columns (SI units, 10 Hz) of vehicles driving straight along +y at constant speed,
    spread over ``lanes`` lanes, ``spacing`` metres apart; vehicle i enters at frame ``first_frame + 2 i``."""
    ids, frame, x, y, lane = [], [], [], [], []
    for i in range(n_vehicles):
        f = np.arange(first_frame + 2 * i, first_frame + 2 * i + frames)
        t = (f - first_frame) / 10.0
        ids.append(np.full(len(f), i + 1))
        frame.append(f)
        lane.append(np.full(len(f), i % lanes + 1))
        x.append((i % lanes + 0.5) * 3.6 + lateral_speed * t)
        y.append(spacing * i + speed * t)
    cat = np.concatenate
    return {
        "Vehicle_ID": cat(ids),
        "Frame_ID": cat(frame),
        "Local_X": cat(x),
        "Local_Y": cat(y),
        "Lane_ID": cat(lane),
        "Global_Time": 1118846980000 + 100 * cat(frame),
        "v_Vel": np.full(len(cat(ids)), speed),
    }


@pytest.fixture
def convoy_file(tmp_path):
    path = tmp_path / "raw" / "trajectories-convoy.txt"
    path.parent.mkdir()
    write_ngsim_raw(path, convoy_columns())
    return path


def tiny_overrides(root, model: str = "swift") -> list[str]:
    hidden = (
        ["model.config.architecture.hidden=8", "model.config.architecture.heads=2", "model.config.architecture.modes=2"]
        if model == "swift"
        else []
    )
    return [
        f"data.root={root}",
        "data.options.minutes=0.25",
        "data.window.stride_sec=2.0",
        "data.batch_size=8",
        "trainer.limit_train_batches=6",
        "trainer.limit_val_batches=2",
        "trainer.progress_bar=false",
        "trainer.max_epochs=3",
        "trainer.patience=100",
        *hidden,
    ]


def tiny_config(root, model: str = "swift", extra=()) -> dict:
    config = load_config(None, [*tiny_overrides(root, model), *extra])
    if model != "swift":
        config["model"] = {"name": model, "config": {"hidden": 8} if model == "lstm" else {}}
    return config


@pytest.fixture(scope="session")
def sim_root(tmp_path_factory):
    root = tmp_path_factory.mktemp("sim")
    for split in ("train", "val", "test"):
        dataset_from_config(tiny_config(root), split, log=False)
    return root


#: Small real data for the tables' ``--quick`` runs: two CommonRoad US-101 scenes and the shortest US-101 recording,
#: copied from ``../shared/data``.
COMMONROAD_SCENES = ("USA_US101-13_1_T-1.xml", "USA_US101-10_1_T-1.xml")
US101_RECORDING = "trajectories-0820am-0835am.txt"


def _copied(tmp_path_factory, name: str, source, files) -> str:
    if not source.is_dir():
        pytest.skip(f"needs {source}")
    folder = tmp_path_factory.mktemp(name)
    for file in files:
        shutil.copy(source / file, folder / file)
    return str(folder)


@pytest.fixture(scope="session")
def small_commonroad(tmp_path_factory) -> str:
    return _copied(tmp_path_factory, "commonroad", SHARED_DATA / "commonroad" / "US101", COMMONROAD_SCENES)


@pytest.fixture(scope="session")
def small_us101(tmp_path_factory) -> str:
    return _copied(tmp_path_factory, "us101", SHARED_DATA / "ngsim" / "us101", (US101_RECORDING,))
