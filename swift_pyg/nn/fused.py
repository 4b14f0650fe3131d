"""Autograd functions over the fused CPU kernels of :mod:`swift_pyg.kernels`, used by :mod:`swift_pyg.nn.mamba`,
:mod:`swift_pyg.nn.graph_learner` and :mod:`swift_pyg.nn.attention` where :func:`swift_pyg.kernels.available`;
the scan, convolution and pair-layer backward passes recompute what they need instead of storing it.
bfloat16/float16 inputs (mixed precision: autocast makes the projections' outputs bfloat16) are computed in
float32 and the output returned in the input's dtype, as ``mamba_ssm`` does on CUDA.

Measured here by ``benchmarks/kernels.py`` (2 threads, medians): a 960 x 28 x 64 scan with 8 states takes 8 ms
forward and 29 ms forward + backward, against 60 and 240 ms for :func:`~swift_pyg.nn.mamba.torch_selective_scan`;
the convolution + SiLU 0.9 and 4.2 ms against 6.6 and 27 ms.
"""
from __future__ import annotations

import torch
from torch import Tensor

from .. import kernels


def compute_dtype(tensor: Tensor) -> torch.dtype:
    """float32 for bfloat16/float16 inputs, else the input's dtype."""
    return torch.float32 if tensor.dtype in kernels.REDUCED_PRECISION else tensor.dtype


def as_kernel_inputs(dtype: torch.dtype, *tensors: Tensor | None) -> list[Tensor | None]:
    """The tensors as a kernel reads them: in ``dtype``, contiguous (None stays None)."""
    return [None if t is None else t.to(dtype).contiguous() for t in tensors]


class FusedScan(torch.autograd.Function):
    """The selective scan (arguments of :func:`~swift_pyg.nn.mamba.selective_scan`)."""

    @staticmethod
    def forward(ctx, u: Tensor, delta: Tensor, A: Tensor, B: Tensor, C: Tensor, D: Tensor, z: Tensor | None,
                delta_bias: Tensor | None, mask: Tensor | None, delta_softplus: bool, reverse: bool) -> Tensor:
        out_dtype, dtype = u.dtype, compute_dtype(u)
        u, delta, A, B, C, D, z = as_kernel_inputs(dtype, u, delta, A, B, C, D, z)
        ctx.has_bias = delta_bias is not None
        bias = delta.new_zeros(u.size(-1)) if delta_bias is None else delta_bias.to(dtype).contiguous()
        steps = torch.ones(u.shape[:2], dtype=torch.uint8) if mask is None else mask.to(torch.uint8).contiguous()
        ctx.options = delta_softplus, reverse
        ctx.save_for_backward(u, delta, A, B, C, D, z, bias, steps)
        return kernels.load().selective_scan_forward(u, delta, A, B, C, D, z, bias, steps, *ctx.options).to(out_dtype)

    @staticmethod
    def backward(ctx, grad: Tensor):
        u, delta, A, B, C, D, z, bias, steps = ctx.saved_tensors
        gu, gdelta, gA, gB, gC, gD, gz, gbias = kernels.load().selective_scan_backward(
            u, delta, A, B, C, D, z, bias, steps, *ctx.options, grad.to(u.dtype).contiguous())
        return (gu, gdelta, gA, gB, gC, gD, gz if z is not None else None, gbias if ctx.has_bias else None,
                None, None, None)


class FusedCausalConvSiLU(torch.autograd.Function):
    """``SiLU(causal depthwise conv over time)``: ``u [Bt, L, E]``, ``weight [E, W]``, ``bias [E]``;
    ``reverse``: anti-causal (the causal convolution of the time-flipped sequence, flipped back)."""

    @staticmethod
    def forward(ctx, u: Tensor, weight: Tensor, bias: Tensor, reverse: bool) -> Tensor:
        out_dtype, dtype = u.dtype, compute_dtype(u)
        u, weight, bias = as_kernel_inputs(dtype, u, weight, bias)
        ctx.reverse = reverse
        ctx.save_for_backward(u, weight, bias)
        return kernels.load().causal_conv_silu_forward(u, weight, bias, reverse).to(out_dtype)

    @staticmethod
    def backward(ctx, grad: Tensor):
        u, weight, bias = ctx.saved_tensors
        return (*kernels.load().causal_conv_silu_backward(u, weight, bias, ctx.reverse, grad.to(u.dtype).contiguous()),
                None)


class FusedPairLayer(torch.autograd.Function):
    """The graph learner's pair first layer (:func:`~swift_pyg.nn.graph_learner.pair_layer`): ``target,
    source [N, C]``, ``geometry [P, F]``, ``weight [C, F]``, ``i, j [P]``, ``scale [P, K]``."""

    @staticmethod
    def forward(ctx, target: Tensor, source: Tensor, geometry: Tensor, weight: Tensor, i: Tensor, j: Tensor,
                scale: Tensor) -> Tensor:
        out_dtype, dtype = target.dtype, compute_dtype(target)
        inputs = as_kernel_inputs(dtype, target, source, geometry, weight) + [i.contiguous(), j.contiguous()]
        inputs += as_kernel_inputs(dtype, scale)
        ctx.save_for_backward(*inputs)
        ctx.dtypes = [t.dtype for t in (target, source, geometry, weight, scale)]
        return kernels.load().pair_layer_forward(*inputs).to(out_dtype)

    @staticmethod
    def backward(ctx, grad: Tensor):
        inputs = ctx.saved_tensors
        gt, gs, gg, gw, gscale = kernels.load().pair_layer_backward(*inputs, grad.to(inputs[0].dtype).contiguous(),
                                                                    ctx.needs_input_grad[2])
        gt, gs, gg, gw, gscale = (g.to(dtype) for g, dtype in zip((gt, gs, gg, gw, gscale), ctx.dtypes))
        return gt, gs, gg if ctx.needs_input_grad[2] else None, gw, None, None, gscale


class FusedAttention(torch.autograd.Function):
    """Multi-head scaled dot-product attention in the projections' layout: ``query [B, Lq, D]``, ``key,
    value [B, Lk, D]`` (``heads`` heads of ``D / heads`` channels), ``keep [B, Lk]`` bool or None (False:
    a masked key); returns ``[B, Lq, D]``, zeros for a query whose keys are all masked."""

    @staticmethod
    def forward(ctx, query: Tensor, key: Tensor, value: Tensor, keep: Tensor | None, heads: int) -> Tensor:
        out_dtype, dtype = query.dtype, compute_dtype(query)
        q, k, v = as_kernel_inputs(dtype, query, key, value)
        keep = torch.empty(0, dtype=torch.uint8) if keep is None else keep.to(torch.uint8).contiguous()
        ctx.heads, ctx.scale = heads, (q.size(-1) // heads) ** -0.5
        out, prob = kernels.load().attention_forward(q, k, v, keep, heads, ctx.scale)
        ctx.save_for_backward(q, k, v, prob)
        ctx.dtypes = query.dtype, key.dtype, value.dtype
        return out.to(out_dtype)

    @staticmethod
    def backward(ctx, grad: Tensor):
        q, k, v, prob = ctx.saved_tensors
        grads = kernels.load().attention_backward(q, k, v, prob, grad.to(q.dtype).contiguous(), ctx.heads, ctx.scale)
        return (*(g.to(dtype) for g, dtype in zip(grads, ctx.dtypes)), None, None)
