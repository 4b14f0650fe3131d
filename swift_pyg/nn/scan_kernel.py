"""The selective scan through the fused CPU kernel of :mod:`swift_pyg.kernels`.

Measured here (``benchmarks/model.py``'s shapes): a 960 x 28 x 64 scan with 8 states takes 9 ms forward and
43 ms forward + backward, against 37 and 320 ms for :func:`~swift_pyg.nn.mamba.torch_selective_scan`.
"""
from __future__ import annotations

import torch
from torch import Tensor

from .. import kernels


class FusedScan(torch.autograd.Function):
    """Autograd wrapper of the kernel (arguments of :func:`~swift_pyg.nn.mamba.selective_scan`); the
    backward recomputes the states instead of storing them."""

    @staticmethod
    def forward(ctx, u: Tensor, delta: Tensor, A: Tensor, B: Tensor, C: Tensor, D: Tensor, z: Tensor | None,
                delta_bias: Tensor | None, mask: Tensor | None, delta_softplus: bool) -> Tensor:
        dtype = u.dtype
        u, delta, A, B, C, D = (t.to(dtype).contiguous() for t in (u, delta, A, B, C, D))
        z = None if z is None else z.to(dtype).contiguous()
        ctx.has_bias = delta_bias is not None
        bias = delta.new_zeros(u.size(-1)) if delta_bias is None else delta_bias.to(dtype).contiguous()
        steps = torch.ones(u.shape[:2], dtype=torch.uint8) if mask is None else mask.to(torch.uint8).contiguous()
        ctx.softplus = delta_softplus
        ctx.save_for_backward(u, delta, A, B, C, D, z, bias, steps)
        return kernels.load().selective_scan_forward(u, delta, A, B, C, D, z, bias, steps, delta_softplus)

    @staticmethod
    def backward(ctx, grad: Tensor):
        u, delta, A, B, C, D, z, bias, steps = ctx.saved_tensors
        gu, gdelta, gA, gB, gC, gD, gz, gbias = kernels.load().selective_scan_backward(
            u, delta, A, B, C, D, z, bias, steps, ctx.softplus, grad.contiguous())
        return (gu, gdelta, gA, gB, gC, gD, gz if z is not None else None, gbias if ctx.has_bias else None,
                None, None)
