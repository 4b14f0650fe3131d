"""Running a benchmark script as its users do: ``python benchmarks/<script> ...`` from the repository root."""

import subprocess
import sys
from pathlib import Path

REPO = Path(__file__).resolve().parents[2]


def run_script(script: str, *args) -> str:
    """The stdout of ``benchmarks/<script> args``; a failing run fails the test with the end of its stderr."""
    done = subprocess.run([sys.executable, str(REPO / "benchmarks" / script), *args], capture_output=True, text=True,
                          cwd=REPO)  # fmt: skip
    assert done.returncode == 0, done.stderr[-3000:]
    return done.stdout
