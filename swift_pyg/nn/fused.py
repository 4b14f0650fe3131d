"""Autograd functions over the fused CPU kernels of :mod:`swift_pyg.kernels`, used by :mod:`swift_pyg.nn.mamba`
where :func:`swift_pyg.kernels.available`; each backward recomputes what it needs instead of storing it.

Measured here (``benchmarks/model.py``'s shapes, 2 threads): a 960 x 28 x 64 scan with 8 states takes 5 ms
forward and 22 ms forward + backward, against 52 and 228 ms for :func:`~swift_pyg.nn.mamba.torch_selective_scan`.
"""
from __future__ import annotations

import torch
from torch import Tensor

from .. import kernels


class FusedScan(torch.autograd.Function):
    """The selective scan (arguments of :func:`~swift_pyg.nn.mamba.selective_scan`)."""

    @staticmethod
    def forward(ctx, u: Tensor, delta: Tensor, A: Tensor, B: Tensor, C: Tensor, D: Tensor, z: Tensor | None,
                delta_bias: Tensor | None, mask: Tensor | None, delta_softplus: bool, reverse: bool) -> Tensor:
        dtype = u.dtype
        u, delta, A, B, C, D = (t.to(dtype).contiguous() for t in (u, delta, A, B, C, D))
        z = None if z is None else z.to(dtype).contiguous()
        ctx.has_bias = delta_bias is not None
        bias = delta.new_zeros(u.size(-1)) if delta_bias is None else delta_bias.to(dtype).contiguous()
        steps = torch.ones(u.shape[:2], dtype=torch.uint8) if mask is None else mask.to(torch.uint8).contiguous()
        ctx.options = delta_softplus, reverse
        ctx.save_for_backward(u, delta, A, B, C, D, z, bias, steps)
        return kernels.load().selective_scan_forward(u, delta, A, B, C, D, z, bias, steps, *ctx.options)

    @staticmethod
    def backward(ctx, grad: Tensor):
        u, delta, A, B, C, D, z, bias, steps = ctx.saved_tensors
        gu, gdelta, gA, gB, gC, gD, gz, gbias = kernels.load().selective_scan_backward(
            u, delta, A, B, C, D, z, bias, steps, *ctx.options, grad.contiguous())
        return (gu, gdelta, gA, gB, gC, gD, gz if z is not None else None, gbias if ctx.has_bias else None,
                None, None, None)


class FusedCausalConvSiLU(torch.autograd.Function):
    """``SiLU(causal depthwise conv over time)``: ``u [Bt, L, E]``, ``weight [E, W]``, ``bias [E]``;
    ``reverse``: anti-causal (the causal convolution of the time-flipped sequence, flipped back)."""

    @staticmethod
    def forward(ctx, u: Tensor, weight: Tensor, bias: Tensor, reverse: bool) -> Tensor:
        u, weight, bias = (t.contiguous() for t in (u, weight.to(u.dtype), bias.to(u.dtype)))
        ctx.reverse = reverse
        ctx.save_for_backward(u, weight, bias)
        return kernels.load().causal_conv_silu_forward(u, weight, bias, reverse)

    @staticmethod
    def backward(ctx, grad: Tensor):
        return (*kernels.load().causal_conv_silu_backward(*ctx.saved_tensors, ctx.reverse, grad.contiguous()), None)
