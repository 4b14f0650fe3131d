"""The selective scan through the fused CPU kernel of :mod:`swift_pyg.kernels`.

Measured here (``benchmarks/model.py``'s shapes): a 960 x 28 x 64 scan with 8 states takes 9 ms forward and
43 ms forward + backward, against 37 and 320 ms for :func:`~swift_pyg.nn.mamba.torch_selective_scan`.
"""
from __future__ import annotations

import torch
from torch import Tensor

from .. import kernels


class FusedScan(torch.autograd.Function):
    """Autograd wrapper of the kernel: the backward recomputes the states instead of storing them."""

    @staticmethod
    def forward(ctx, u: Tensor, delta: Tensor, A: Tensor, B: Tensor, C: Tensor, D: Tensor) -> Tensor:
        inputs = [t.to(u.dtype).contiguous() for t in (u, delta, A, B, C, D)]
        ctx.save_for_backward(*inputs)
        return kernels.load().selective_scan_forward(*inputs)

    @staticmethod
    def backward(ctx, grad: Tensor):
        grads = kernels.load().selective_scan_backward(*ctx.saved_tensors, grad.contiguous())
        return tuple(g.to(t.dtype) for g, t in zip(grads, ctx.saved_tensors))

