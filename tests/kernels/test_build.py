import os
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


def test_a_lock_left_by_a_killed_build_is_removed(tmp_path):
    """PyTorch's builder waits for its lock file forever; one older than any build is removed, a fresh one kept."""
    assert not kernels.clear_stale_lock(tmp_path)
    lock = tmp_path / "lock"
    lock.touch()
    assert not kernels.clear_stale_lock(tmp_path) and lock.exists()  # a build may be running
    old = time.time() - kernels.STALE_LOCK_SECONDS - 60
    os.utime(lock, (old, old))
    with pytest.warns(RuntimeWarning, match="stale build lock"):
        assert kernels.clear_stale_lock(tmp_path)
    assert not lock.exists()


def test_each_source_tree_builds_in_its_own_folder(tmp_path):
    """Two checkouts (a working tree and a snapshot) sharing one extensions folder must not rebuild each
    other's kernels: the name, hence the build folder, follows the sources' folder and this CPU."""
    here = kernels.build_name()
    assert here == kernels.build_name(kernels.SOURCES[0].parent) and here.startswith("swift_pyg_kernels_")
    assert kernels.build_name(tmp_path) != here
    assert kernels.build_name(tmp_path / "." / "") == kernels.build_name(tmp_path)
