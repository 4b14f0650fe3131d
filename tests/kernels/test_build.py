import os
import socket
import subprocess
import sys
import time

import pytest

from swift_pyg import kernels

from ..conftest import kernels_or_skip


def test_the_kernels_build_wherever_a_compiler_is_present():
    """Fails (not skips) when a C++ compiler is present and the build fails: CI then cannot pass with every
    fused-versus-reference test skipped."""
    kernels_or_skip()
    module = kernels.load()
    assert all(hasattr(module, name) for name in ("selective_scan_forward", "anneal"))


def test_a_failed_build_with_a_compiler_present_fails(monkeypatch):
    from .. import conftest

    monkeypatch.setattr(conftest, "load_kernel", lambda: None)
    monkeypatch.setenv("SWIFT_PYG_CPU_KERNEL", "1")
    monkeypatch.setattr(conftest.shutil, "which", lambda name: f"/usr/bin/{name}")
    with pytest.raises(pytest.fail.Exception, match="failed to build"):
        conftest.kernels_or_skip()
    monkeypatch.setattr(conftest.shutil, "which", lambda name: None)
    with pytest.raises(pytest.skip.Exception, match="no C\\+\\+ compiler"):
        conftest.kernels_or_skip()


@pytest.mark.reliability("hangs", "handled")
def test_a_lock_left_by_a_killed_build_is_broken_at_once(tmp_path):
    """A build killed mid-way leaves its lock (and PyTorch's, which PyTorch waits for forever): the next process
    sees that the owner is gone, breaks both and builds, without waiting."""
    dead = subprocess.Popen([sys.executable, "-c", "pass"])
    dead.wait()
    (tmp_path / "swift_pyg.lock").write_text(f"{dead.pid} {socket.gethostname()}")
    (tmp_path / "lock").touch()
    start = time.monotonic()
    with pytest.warns(RuntimeWarning, match=f"broke the build lock .* of process {dead.pid}, which is gone"):
        with kernels.build_lock(tmp_path, wait=30):
            assert (tmp_path / "swift_pyg.lock").read_text().split()[0] == str(os.getpid())
            assert not (tmp_path / "lock").exists()
    assert time.monotonic() - start < 5 and not (tmp_path / "swift_pyg.lock").exists()


@pytest.mark.reliability("hangs", "clear error")
def test_a_build_held_too_long_by_a_live_process_is_waited_for_a_bounded_time(tmp_path):
    alive = subprocess.Popen([sys.executable, "-c", "import time; time.sleep(30)"])
    try:
        (tmp_path / "swift_pyg.lock").write_text(f"{alive.pid} {socket.gethostname()}")
        with pytest.raises(TimeoutError, match=f"held by process {alive.pid}"):
            with kernels.build_lock(tmp_path, wait=0.5):
                pass
        assert (tmp_path / "swift_pyg.lock").exists()  # the live owner's lock is left alone
    finally:
        alive.kill()
        alive.wait()


def test_each_source_tree_builds_in_its_own_folder(tmp_path):
    """Two checkouts (a working tree and a snapshot) sharing one extensions folder must not rebuild each
    other's kernels: the name, hence the build folder, follows the sources' folder and this CPU."""
    here = kernels.build_name()
    assert here == kernels.build_name(kernels.SOURCES[0].parent) and here.startswith("swift_pyg_kernels_")
    assert kernels.build_name(tmp_path) != here
    assert kernels.build_name(tmp_path / "." / "") == kernels.build_name(tmp_path)


@pytest.mark.reliability("hangs", "handled")
def test_a_build_that_hangs_is_stopped_and_the_process_runs_on_pytorch(tmp_path):
    """A compiler that never returns: the build (in a child process of its own) is killed after
    ``SWIFT_PYG_BUILD_SECONDS`` and the process goes on without the kernels, saying why; no hang."""
    compiler = tmp_path / "hanging-c++"
    compiler.write_text("#!/bin/sh\nsleep 300\n")
    compiler.chmod(0o755)
    env = {**os.environ, "CXX": str(compiler), "TORCH_EXTENSIONS_DIR": str(tmp_path / "extensions"),
           "SWIFT_PYG_BUILD_SECONDS": "3", "SWIFT_PYG_CPU_KERNEL": "1"}  # fmt: skip
    code = "from swift_pyg import kernels; print('loaded:', kernels.load())"
    start = time.monotonic()
    result = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True, timeout=120)
    assert result.returncode == 0, result.stderr[-2000:]
    assert "loaded: None" in result.stdout and "took more than 3 s" in result.stderr
    assert time.monotonic() - start < 60
    assert not (tmp_path / "extensions" / kernels.build_name() / "swift_pyg.lock").exists()


@pytest.mark.reliability("side effects", "handled")
def test_the_build_does_not_read_a_numpy_being_installed(tmp_path, monkeypatch):
    """``make test`` builds the kernels while uv installs the extras, numpy among them: the build's own process
    never imports numpy, so that a half-written one (here a package without its modules) cannot break it."""
    kernels_or_skip()
    half_written = tmp_path / "numpy"
    half_written.mkdir()
    (half_written / "__init__.py").write_text("")
    monkeypatch.setenv("PYTHONPATH", os.pathsep.join([str(tmp_path), os.environ.get("PYTHONPATH", "")]))
    kernels._build_bounded(300)  # the child builds (here: finds the build up to date) and imports the kernels
