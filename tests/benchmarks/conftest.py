"""Small real data for the benchmarks' ``--quick`` runs: two CommonRoad US-101 scenes and the shortest US-101
recording, copied from ``../shared/data`` (the full folders are the benchmarks' defaults)."""

import shutil

import pytest

from .scripts import REPO

SHARED = REPO.parent / "shared" / "data"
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
    return _copied(tmp_path_factory, "commonroad", SHARED / "commonroad" / "US101", COMMONROAD_SCENES)


@pytest.fixture(scope="session")
def small_us101(tmp_path_factory) -> str:
    return _copied(tmp_path_factory, "us101", SHARED / "ngsim" / "us101", (US101_RECORDING,))
