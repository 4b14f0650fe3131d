"""Running a benchmark script as ``python benchmarks/<script> ...`` does, in this process (:func:`run_as_main`)."""

from ..scripts import REPO, run_as_main

__all__ = ["REPO", "run_script"]


def run_script(script: str, *args, code: int = 0) -> str:
    """The stdout of ``benchmarks/<script> args`` (its stderr where it exits with an error), as :func:`run_as_main`."""
    return run_as_main(REPO / "benchmarks" / script, *args, code=code)
