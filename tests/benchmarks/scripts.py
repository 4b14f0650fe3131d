"""Running a benchmark script as ``python benchmarks/<script> ...`` does, in this process (:func:`run_as_main`)."""

import runpy

from ..scripts import REPO, run_as_main

__all__ = ["REPO", "run_script", "with_malloc_env"]

#: The allocator settings a benchmark script re-executes itself with (``_common.with_malloc_settings``).
MALLOC_ENV = runpy.run_path(str(REPO / "benchmarks" / "_common.py"))["MALLOC_ENV"]


def with_malloc_env(monkeypatch) -> None:
    """Set :data:`MALLOC_ENV`, as after a script's own re-execution with it: a script run in this process (or its
    module loaded) then does not re-execute the test process."""
    for key, value in MALLOC_ENV.items():
        monkeypatch.setenv(key, value)


def run_script(script: str, *args, code: int = 0) -> str:
    """The stdout of ``benchmarks/<script> args`` (its stderr where it exits with an error), as :func:`run_as_main`."""
    return run_as_main(REPO / "benchmarks" / script, *args, code=code)
