"""The fused CPU kernel of the selective scan (``csrc/selective_scan.cpp``), compiled on first use.

PyTorch runs the step-by-step scan as half a dozen full passes over memory per step, forward and backward;
the kernel keeps each sequence's state in cache and does one pass (measured in ``benchmarks/model.py``:
a 960 x 28 x 64 scan with 8 states takes 9 ms forward and 43 ms forward + backward, against 37 and 320 ms).
It is built with :func:`torch.utils.cpp_extension.load` (g++ and ninja; about 30 s once, then cached in
``TORCH_EXTENSIONS_DIR``) for this machine's instruction set. Where it cannot be built, or with
``SWIFT_PYG_CPU_KERNEL=0``, :func:`swift_pyg.nn.selective_scan` stays on PyTorch operations, with a warning
saying why.

The library is not linked with ``-ffast-math`` (only compiled with it), so the process's floating-point
mode (denormals) is left alone; the fast-math reassociation only reorders the sums over channels.
"""
from __future__ import annotations

import hashlib
import os
import platform
import warnings
from functools import lru_cache
from pathlib import Path

import torch
from torch import Tensor

SOURCE = Path(__file__).parent / "csrc" / "selective_scan.cpp"


def _cpu_tag() -> str:
    """A short fingerprint of this CPU's instruction set, so that a build with ``-march=native`` is never
    loaded on another CPU sharing the same extensions folder."""
    flags = platform.machine()
    try:
        flags += next(line for line in Path("/proc/cpuinfo").read_text().splitlines() if line.startswith("flags"))
    except (OSError, StopIteration):
        pass
    return hashlib.sha1(flags.encode()).hexdigest()[:10]


@lru_cache(maxsize=1)
def load_kernel():
    """The compiled extension module, or None (with one warning) where it cannot be used."""
    if os.environ.get("SWIFT_PYG_CPU_KERNEL", "1") == "0":
        return None
    try:
        from torch.utils.cpp_extension import load
        native = ["-march=native"] if platform.machine() in ("x86_64", "AMD64", "aarch64") else []
        return load(f"swift_pyg_selective_scan_{_cpu_tag()}", [str(SOURCE)],
                    extra_cflags=["-O3", "-ffast-math", *native], verbose=False)
    except Exception as error:  # noqa: BLE001 - no compiler, no ninja, a failed build: all mean "fall back"
        warnings.warn(f"swift_pyg: the fused CPU selective scan could not be built ({type(error).__name__}: "
                      f"{str(error).strip().splitlines()[-1] if str(error).strip() else ''}); "
                      "using the PyTorch scan, which is several times slower", RuntimeWarning, stacklevel=3)
        return None


class FusedScan(torch.autograd.Function):
    """Autograd wrapper of the kernel: the backward recomputes the states instead of storing them."""

    @staticmethod
    def forward(ctx, u: Tensor, delta: Tensor, A: Tensor, B: Tensor, C: Tensor, D: Tensor) -> Tensor:
        inputs = [t.to(u.dtype).contiguous() for t in (u, delta, A, B, C, D)]
        ctx.save_for_backward(*inputs)
        return load_kernel().forward(*inputs)

    @staticmethod
    def backward(ctx, grad: Tensor):
        grads = load_kernel().backward(*ctx.saved_tensors, grad.contiguous())
        return tuple(g.to(t.dtype) for g, t in zip(grads, ctx.saved_tensors))


def fused_scan_available(u: Tensor) -> bool:
    """Whether :class:`FusedScan` serves this input (a float32/float64 CPU tensor, kernel built)."""
    return u.device.type == "cpu" and u.dtype in (torch.float32, torch.float64) and load_kernel() is not None
