"""Fused CPU kernels (``csrc/``), compiled on first use: the selective scan of :mod:`swift_pyg.nn.mamba`
(and its short causal convolution + SiLU), the first layer of the graph learner's pair MLPs
(:func:`swift_pyg.nn.graph_learner.pair_layer`), attention over short key sequences
(:class:`swift_pyg.nn.fused.FusedAttention`) and the annealing chains of :mod:`swift_pyg.smallworld.anneal`.

PyTorch runs each as many small passes over memory; a kernel keeps each sequence's (agent's, pair's)
state in cache and does one pass. They are built with :func:`torch.utils.cpp_extension.load` (g++ and
ninja; once, then cached in ``TORCH_EXTENSIONS_DIR``) for this machine's instruction set. Where
they cannot be built, or with ``SWIFT_PYG_CPU_KERNEL=0``, every caller stays on its PyTorch operations
(with one warning saying why), which also serve CUDA and remain the reference in the tests.

The library is compiled with ``-ffast-math`` but not linked with it, so the process's floating-point mode
(denormals) is left alone; the reassociation only reorders sums.
"""

from __future__ import annotations

import hashlib
import os
import platform
import socket
import time
import warnings
from contextlib import contextmanager
from functools import lru_cache
from pathlib import Path

import torch

SOURCES = [
    Path(__file__).parent / "csrc" / name
    for name in (
        "bindings.cpp",
        "selective_scan.cpp",
        "causal_conv.cpp",
        "pair_layer.cpp",
        "attention.cpp",
        "anneal.cpp",
    )
]


def build_name(sources: Path = SOURCES[0].parent) -> str:
    """The extension's name, which names its build folder: a fingerprint of this CPU's instruction set (a
    build with ``-march=native`` is never loaded on another CPU sharing the extensions folder) and of the
    ``sources`` folder (the build files name their source paths, so two checkouts sharing one folder would
    rebuild each other's kernels in turn)."""
    flags = platform.machine()
    try:
        flags += next(line for line in Path("/proc/cpuinfo").read_text().splitlines() if line.startswith("flags"))
    except (OSError, StopIteration):
        pass
    tag = hashlib.sha1(f"{flags}\0{Path(sources).resolve()}".encode()).hexdigest()[:10]
    return f"swift_pyg_kernels_{tag}"


#: How long a process waits for another's build of the kernels (seconds) before it runs on PyTorch operations.
BUILD_WAIT_SECONDS = 10 * 60


def _lock_owner(lock: Path) -> tuple[int, str] | None:
    """The (pid, host) written in a build lock, or None where it cannot be read (a lock being written)."""
    try:
        pid, host = lock.read_text().split()
        return int(pid), host
    except (OSError, ValueError):
        return None


def _alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:  # another user's process
        return True
    return True


@contextmanager
def build_lock(folder: str | Path, wait: float = BUILD_WAIT_SECONDS):
    """Hold the build folder's lock, ``swift_pyg.lock`` with the owner's pid and host: one process builds, the
    others wait for it, at most ``wait`` seconds (then :class:`TimeoutError`). A lock whose owner on this host
    is gone was left by a killed build: it is broken with a warning, and with it PyTorch's own ``lock`` file in the
    folder (which PyTorch would wait for forever; only the holder of this lock builds, so it is stale too)."""
    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    lock, host = folder / "swift_pyg.lock", socket.gethostname()
    deadline = time.monotonic() + wait
    while True:
        try:
            fd = os.open(lock, os.O_CREAT | os.O_EXCL | os.O_WRONLY)
        except FileExistsError:
            owner = _lock_owner(lock)
            if owner is not None and owner[1] == host and not _alive(owner[0]):
                lock.unlink(missing_ok=True)
                warnings.warn(f"swift_pyg: broke the build lock {lock} of process {owner[0]}, which is gone",
                              RuntimeWarning, stacklevel=3)  # fmt: skip
                continue
            if time.monotonic() > deadline:
                raise TimeoutError(
                    f"{lock} is held by process {owner[0] if owner else '?'} after {wait:.0f} s"
                ) from None
            time.sleep(0.2)
            continue
        with os.fdopen(fd, "w") as f:
            f.write(f"{os.getpid()} {host}")
        break
    try:
        (folder / "lock").unlink(missing_ok=True)  # PyTorch's, left by a build killed before ours
        yield
    finally:
        lock.unlink(missing_ok=True)


#: How long a build may take (seconds; ``SWIFT_PYG_BUILD_SECONDS``) before it is killed and the process runs on
#: PyTorch operations.
BUILD_SECONDS = 10 * 60


def _flags() -> tuple[list[str], list[str]]:
    machine = platform.machine()
    native = ["-march=native"] if machine in ("x86_64", "AMD64", "aarch64") else []
    if machine in ("x86_64", "AMD64"):  # 512-bit vectors where the CPU has them (a faster scan)
        native.append("-mprefer-vector-width=512")
    return ["-O3", "-ffast-math", "-fopenmp", *native], ["-fopenmp"]


def compile_extension():
    """Build (where out of date) and import the extension in this process: PyTorch's ``cpp_extension.load``."""
    from torch.utils.cpp_extension import load as build

    cflags, ldflags = _flags()
    return build(build_name(), [str(p) for p in SOURCES], extra_cflags=cflags, extra_ldflags=ldflags, verbose=False)


def _up_to_date(folder: Path, name: str) -> bool:
    library = folder / f"{name}.so"
    return library.is_file() and library.stat().st_mtime >= max(p.stat().st_mtime for p in SOURCES)


def _build_bounded(seconds: float) -> None:
    """Build the extension in a child process (its own session: the compiler processes with it), killed after
    ``seconds``: a build that hangs raises :class:`TimeoutError` instead of holding this process."""
    import signal
    import subprocess
    import sys

    # The build needs no numpy: blocked in the child, so that a numpy being installed meanwhile (`make test` builds
    # while uv installs the extras) cannot break it half-written.
    build = "import sys; sys.modules['numpy'] = None; from swift_pyg.kernels import compile_extension as c; c()"
    child = subprocess.Popen(
        [sys.executable, "-c", build],
        stdout=subprocess.DEVNULL,
        stderr=subprocess.PIPE,
        text=True,
        start_new_session=True,
    )
    try:
        _, errors = child.communicate(timeout=seconds)
    except subprocess.TimeoutExpired:
        os.killpg(child.pid, signal.SIGKILL)
        child.wait()
        raise TimeoutError(
            f"the build took more than {seconds:g} s (SWIFT_PYG_BUILD_SECONDS) and was stopped"
        ) from None
    if child.returncode != 0:
        raise RuntimeError((errors or "").strip() or f"the build exited with status {child.returncode}")


@lru_cache(maxsize=1)
def load():
    """The compiled extension module, or None (with one warning) where it cannot be used: no compiler, a failed
    build, another process's build waited for too long, or a build of its own that took longer than
    :data:`BUILD_SECONDS` (built in a child process, so that a hung compiler is killed, never waited for)."""
    if os.environ.get("SWIFT_PYG_CPU_KERNEL", "1") == "0":
        return None
    try:
        from torch.utils.cpp_extension import _get_build_directory

        name = build_name()
        folder = Path(_get_build_directory(name, verbose=False))
        with build_lock(folder):
            if not _up_to_date(folder, name):
                _build_bounded(float(os.environ.get("SWIFT_PYG_BUILD_SECONDS", BUILD_SECONDS)))
            return compile_extension()  # built: imported
    except Exception as error:  # noqa: BLE001 - no compiler or ninja, a failed build, a wait too long: fall back
        text = str(error).strip()
        warnings.warn(
            f"swift_pyg: the fused CPU kernels could not be built ({type(error).__name__}: "
            f"{text.splitlines()[-1] if text else ''}); using PyTorch operations, which are several "
            "times slower on the CPU",
            RuntimeWarning,
            stacklevel=3,
        )
        return None


#: Dtypes that callers of the kernels compute in float32 (mixed precision).
REDUCED_PRECISION = (torch.bfloat16, torch.float16)


def available(tensor: torch.Tensor, reduced_precision: bool = False) -> bool:
    """Whether the kernels serve this tensor: float32/float64 on the CPU, kernels built; with
    ``reduced_precision`` also :data:`REDUCED_PRECISION` (the caller computes in float32, as under autocast)."""
    dtypes = (torch.float32, torch.float64) + (REDUCED_PRECISION if reduced_precision else ())
    return tensor.device.type == "cpu" and tensor.dtype in dtypes and built()


@torch.compiler.assume_constant_result
def built() -> bool:
    """Whether the kernels are built (:func:`load`): a constant of the process, which ``torch.compile`` reads
    once instead of tracing the build."""
    return load() is not None
