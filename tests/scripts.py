"""Running a script as ``python <script> ...`` (from the repository root, or a given folder) does, in this process
(as ``__main__``, its folder first on ``sys.path``), so that each run spares the interpreter's start and imports."""

import io
import os
import runpy
import sys
from contextlib import redirect_stderr, redirect_stdout
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]


def run_as_main(path: Path, *args, code: int = 0, cwd: Path = REPO) -> str:
    """The stdout of ``python path args`` run in ``cwd`` (its stderr where it exits with an error); a run that exits
    with another code than ``code`` fails the test."""
    argv, search, cwd, out, err = sys.argv, list(sys.path), os.getcwd(), io.StringIO(), io.StringIO()
    sys.argv, sys.path[:0] = [str(path), *map(str, args)], [str(path.parent)]
    os.chdir(cwd)
    exited = 0
    try:
        with redirect_stdout(out), redirect_stderr(err):
            runpy.run_path(str(path), run_name="__main__")
    except SystemExit as stop:
        exited = stop.code or 0
    finally:
        sys.argv, sys.path[:], _ = argv, search, os.chdir(cwd)
    assert exited == code, f"{path.name} exited with {exited}:\n{err.getvalue()[-3000:]}"
    return err.getvalue() if code else out.getvalue()
