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
import time
import warnings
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


#: A build lock older than this (seconds) was left by a build that was killed: the build takes about a minute.
STALE_LOCK_SECONDS = 15 * 60


def clear_stale_lock(folder: str | Path, max_age: float = STALE_LOCK_SECONDS) -> bool:
    """Remove the ``lock`` file of a build folder when it is older than ``max_age`` seconds (with a warning
    naming it): PyTorch's builder waits for that file forever, so a build killed mid-way would hang every
    later process. Returns whether a lock was removed."""
    lock = Path(folder) / "lock"
    try:
        age = time.time() - lock.stat().st_mtime
    except OSError:
        return False
    if age < max_age:
        return False
    lock.unlink(missing_ok=True)
    warnings.warn(
        f"swift_pyg: removed the stale build lock {lock} ({age / 60:.0f} min old)", RuntimeWarning, stacklevel=2
    )
    return True


@lru_cache(maxsize=1)
def load():
    """The compiled extension module, or None (with one warning) where it cannot be used."""
    if os.environ.get("SWIFT_PYG_CPU_KERNEL", "1") == "0":
        return None
    try:
        from torch.utils.cpp_extension import _get_build_directory
        from torch.utils.cpp_extension import load as build

        name = build_name()
        clear_stale_lock(_get_build_directory(name, verbose=False))
        machine = platform.machine()
        native = ["-march=native"] if machine in ("x86_64", "AMD64", "aarch64") else []
        if machine in ("x86_64", "AMD64"):  # 512-bit vectors where the CPU has them (a faster scan)
            native.append("-mprefer-vector-width=512")
        return build(
            name,
            [str(p) for p in SOURCES],
            extra_cflags=["-O3", "-ffast-math", "-fopenmp", *native],
            extra_ldflags=["-fopenmp"],
            verbose=False,
        )
    except Exception as error:  # noqa: BLE001 - no compiler, no ninja, a failed build: all mean "fall back"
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
    return tensor.device.type == "cpu" and tensor.dtype in dtypes and load() is not None
