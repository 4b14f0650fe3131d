"""The wheel a user installs carries what the package reads at run time: the shipped configurations (one per
dataset of the registry, the model files), the kernels' sources, the simulator's calibration, the licence and
the typing marker."""

import shutil
import subprocess
import sys
import zipfile

from swift_pyg.config.named import named_configs
from swift_pyg.data import DATASETS

from .conftest import REPO


def test_the_wheel_carries_the_configurations_the_kernels_and_the_licence(tmp_path):
    source = tmp_path / "source"  # a copy: a build in the checkout would leave build/ there
    shutil.copytree(REPO / "swift_pyg", source / "swift_pyg", ignore=shutil.ignore_patterns("__pycache__"))
    for name in ("setup.cfg", "pyproject.toml", "README.md", "LICENSE"):
        shutil.copy(REPO / name, source / name)
    subprocess.run(
        [sys.executable, "-m", "pip", "wheel", "--no-deps", "--no-build-isolation", "-q", str(source)]
        + ["-w", str(tmp_path)],
        check=True,
        capture_output=True,
        timeout=300,
    )
    (wheel,) = tmp_path.glob("swift_pyg-*.whl")
    names = set(zipfile.ZipFile(wheel).namelist())
    assert {f"swift_pyg/configs/{source}.yaml" for source in DATASETS} <= names
    assert {f"swift_pyg/{p.relative_to(REPO / 'swift_pyg').as_posix()}" for p in named_configs().values()} <= names
    assert {"swift_pyg/py.typed", "swift_pyg/kernels/csrc/selective_scan.cpp"} <= names
    assert "swift_pyg/sim/calibration_us101.json" in names
    assert any(n.endswith(".dist-info/licenses/LICENSE") for n in names)
