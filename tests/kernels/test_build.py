from swift_pyg import kernels

from ..conftest import kernels_or_skip


def test_the_kernels_build_wherever_a_compiler_is_present():
    """Fails (not skips) when a C++ compiler is present and the build fails: CI then cannot pass with every
    fused-versus-reference test skipped."""
    kernels_or_skip()
    module = kernels.load()
    assert all(hasattr(module, name) for name in ("selective_scan_forward", "anneal"))


def test_a_failed_build_with_a_compiler_present_fails(monkeypatch):
    import pytest

    from .. import conftest

    monkeypatch.setattr(conftest, "load_kernel", lambda: None)
    monkeypatch.setenv("SWIFT_PYG_CPU_KERNEL", "1")
    monkeypatch.setattr(conftest.shutil, "which", lambda name: f"/usr/bin/{name}")
    with pytest.raises(pytest.fail.Exception, match="failed to build"):
        conftest.kernels_or_skip()
    monkeypatch.setattr(conftest.shutil, "which", lambda name: None)
    with pytest.raises(pytest.skip.Exception, match="no C\\+\\+ compiler"):
        conftest.kernels_or_skip()
