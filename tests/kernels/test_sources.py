import configparser
import fnmatch
import re
from pathlib import Path

from swift_pyg import kernels

ROOT = Path(__file__).resolve().parents[2]


def test_an_installed_package_carries_every_kernel_source_and_header():
    """setup.cfg's package_data for swift_pyg.kernels covers the compiled sources and the headers they include
    (a wheel without one cannot build the kernels and falls back to PyTorch operations)."""
    config = configparser.ConfigParser()
    config.read(ROOT / "setup.cfg")
    patterns = [p.strip() for p in config["options.package_data"]["swift_pyg.kernels"].split(",")]
    package = Path(kernels.__file__).parent
    needed = {source.relative_to(package).as_posix() for source in kernels.SOURCES}
    for source in kernels.SOURCES:
        needed |= {f"csrc/{name}" for name in re.findall(r'#include "([^"]+)"', source.read_text())}
    assert "csrc/common.h" in needed
    assert all(any(fnmatch.fnmatch(name, pattern) for pattern in patterns) for name in needed), (needed, patterns)
