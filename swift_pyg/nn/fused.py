"""Autograd functions over the fused CPU kernels of :mod:`swift_pyg.kernels`, used by :mod:`swift_pyg.nn.mamba`
(a Mamba block between its projections, and the standalone selective scan), :mod:`swift_pyg.nn.graph_learner`
and :mod:`swift_pyg.nn.attention` where :func:`swift_pyg.kernels.available`; the scan, convolution and
pair-layer backward passes recompute what they need instead of storing it.
bfloat16/float16 inputs (mixed precision: autocast makes the projections' outputs bfloat16) are computed in
float32 and the output returned in the input's dtype, as ``mamba_ssm`` does on CUDA.

The kernels are called as the ``torch.library`` custom operators of :mod:`swift_pyg.kernels.ops`, so that
``torch.compile`` traces through these functions. Every backward pass is marked once-differentiable: a double
backward raises instead of returning a wrong result. ``benchmarks/kernels.py`` compares each function with its
PyTorch operations.
"""

from __future__ import annotations

import torch
import torch.nn.functional as F
from torch import Tensor
from torch.autograd.function import once_differentiable

from .. import kernels
from ..kernels import ops


def compute_dtype(tensor: Tensor) -> torch.dtype:
    """float32 for bfloat16/float16 inputs, else the input's dtype."""
    return torch.float32 if tensor.dtype in kernels.REDUCED_PRECISION else tensor.dtype


def as_kernel_inputs(dtype: torch.dtype, *tensors: Tensor | None) -> list[Tensor | None]:
    """The tensors as a kernel reads them: in ``dtype``, contiguous (None stays None)."""
    return [None if t is None else t.to(dtype).contiguous() for t in tensors]


class FusedScan(torch.autograd.Function):
    """The selective scan (arguments of :func:`~swift_pyg.nn.mamba.selective_scan`)."""

    @staticmethod
    def forward(
        ctx,
        u: Tensor,
        delta: Tensor,
        A: Tensor,
        B: Tensor,
        C: Tensor,
        D: Tensor,
        z: Tensor | None,
        delta_bias: Tensor | None,
        mask: Tensor | None,
        delta_softplus: bool,
        reverse: bool,
    ) -> Tensor:
        out_dtype, dtype = u.dtype, compute_dtype(u)
        u, delta, A, B, C, D, z = as_kernel_inputs(dtype, u, delta, A, B, C, D, z)
        ctx.has_bias = delta_bias is not None
        bias = delta.new_zeros(u.size(-1)) if delta_bias is None else delta_bias.to(dtype).contiguous()
        steps = torch.ones(u.shape[:2], dtype=torch.uint8) if mask is None else mask.to(torch.uint8).contiguous()
        ctx.options = delta_softplus, reverse
        ctx.save_for_backward(u, delta, A, B, C, D, z, bias, steps)
        return ops.selective_scan_forward(u, delta, A, B, C, D, z, bias, steps, *ctx.options).to(out_dtype)

    @staticmethod
    @once_differentiable
    def backward(ctx, grad: Tensor):
        u, delta, A, B, C, D, z, bias, steps = ctx.saved_tensors
        gB, gC, gz = torch.empty_like(B), torch.empty_like(C), None if z is None else torch.empty_like(z)
        gu, gdelta, gA, gD, gbias = ops.selective_scan_backward(
            u, delta, A, B, C, D, z, bias, steps, *ctx.options, grad.to(u.dtype).contiguous(), gB, gC, gz
        )
        return gu, gdelta, gA, gB, gC, gD, gz, gbias if ctx.has_bias else None, None, None, None


class FusedMambaInner(torch.autograd.Function):
    """A Mamba block between its two projections (:meth:`~swift_pyg.nn.mamba.Mamba.gated_scan`), as
    ``mamba_ssm``'s ``mamba_inner_fn`` is on CUDA: ``xz [Bt, L, 2E]`` (in_proj's output: input half, gate half)
    through the causal depthwise convolution + SiLU (``conv_weight [E, W]``, ``conv_bias [E]``; anti-causal with
    ``reverse``), x_proj (``[R + 2N, E]``: low-rank step sizes, B, C), dt_proj (``[E, R]`` and its bias) and the
    gated selective scan (``A [E, N]``, ``D [E]``, ``mask [Bt, L]`` bool or None); returns ``[Bt, L, E]``.

    The kernels read the halves of xz and the columns of x_proj's output as strided views and the backward
    pass writes their gradients in place, where autograd over the separate operations copies the halves,
    concatenates their gradients and adds the two gradients of the convolution's output. Under autocast it
    computes in float32 (its inputs cast), as the kernels do."""

    @staticmethod
    @torch.amp.custom_fwd(device_type="cpu", cast_inputs=torch.float32)
    def forward(
        ctx,
        xz: Tensor,
        conv_weight: Tensor,
        conv_bias: Tensor,
        x_proj_weight: Tensor,
        dt_proj_weight: Tensor,
        dt_proj_bias: Tensor,
        A: Tensor,
        D: Tensor,
        mask: Tensor | None,
        reverse: bool,
    ) -> Tensor:
        out_dtype = xz.dtype
        inputs = as_kernel_inputs(
            compute_dtype(xz), xz, conv_weight, conv_bias, x_proj_weight, dt_proj_weight, dt_proj_bias, A, D
        )
        xz, conv_weight, conv_bias, x_proj_weight, dt_proj_weight, dt_proj_bias, A, D = inputs
        E, R, N = xz.size(-1) // 2, dt_proj_weight.size(1), A.size(1)
        steps = torch.ones(xz.shape[:2], dtype=torch.uint8) if mask is None else mask.to(torch.uint8).contiguous()
        u = ops.causal_conv_silu_forward(xz[..., :E], conv_weight, conv_bias, reverse)
        x_dbl = F.linear(u, x_proj_weight)  # [Bt, L, R + 2N]
        delta = F.linear(x_dbl[..., :R], dt_proj_weight)
        y = ops.selective_scan_forward(
            u, delta, A, x_dbl[..., R : R + N], x_dbl[..., R + N :], D, xz[..., E:], dt_proj_bias, steps, True, reverse
        )
        ctx.reverse = reverse
        ctx.save_for_backward(*inputs, steps, u, x_dbl, delta)
        return y.to(out_dtype)

    @staticmethod
    @torch.amp.custom_bwd(device_type="cpu")
    @once_differentiable
    def backward(ctx, grad: Tensor):
        xz, conv_weight, conv_bias, x_proj_weight, dt_proj_weight, dt_proj_bias, A, D, steps, u, x_dbl, delta = (
            ctx.saved_tensors
        )
        E, R, N = xz.size(-1) // 2, dt_proj_weight.size(1), A.size(1)
        gxz, g_dbl = torch.empty_like(xz), torch.empty_like(x_dbl)
        gu, gdelta, gA, gD, gbias = ops.selective_scan_backward(
            u,
            delta,
            A,
            x_dbl[..., R : R + N],
            x_dbl[..., R + N :],
            D,
            xz[..., E:],
            dt_proj_bias,
            steps,
            True,
            ctx.reverse,
            grad.to(u.dtype).contiguous(),
            g_dbl[..., R : R + N],
            g_dbl[..., R + N :],
            gxz[..., E:],
        )
        gdelta, g_dbl, x_dbl = gdelta.view(-1, E), g_dbl.view(-1, R + 2 * N), x_dbl.view(-1, R + 2 * N)
        g_dbl[:, :R] = gdelta @ dt_proj_weight
        g_dt_proj = gdelta.t() @ x_dbl[:, :R]
        gu.view(-1, E).addmm_(g_dbl, x_proj_weight)  # the scan's u and x_proj's input
        g_x_proj = g_dbl.t() @ u.view(-1, E)
        g_conv_weight, g_conv_bias = ops.causal_conv_silu_backward(
            xz[..., :E], conv_weight, conv_bias, ctx.reverse, gu, gxz[..., :E]
        )
        # in the compute dtype: autograd casts each gradient to its input's dtype
        return gxz, g_conv_weight, g_conv_bias, g_x_proj, g_dt_proj, gbias, gA, gD, None, None


class FusedPairLayer(torch.autograd.Function):
    """The graph learner's pair first layer (:func:`~swift_pyg.nn.graph_learner.pair_layer`): ``target,
    source [N, C]``, ``geometry [P, F]``, ``weight [C, F]``, ``i, j [P]``, ``scale [P, K]``."""

    @staticmethod
    def forward(
        ctx, target: Tensor, source: Tensor, geometry: Tensor, weight: Tensor, i: Tensor, j: Tensor, scale: Tensor
    ) -> Tensor:
        out_dtype, dtype = target.dtype, compute_dtype(target)
        inputs = as_kernel_inputs(dtype, target, source, geometry, weight) + [i.contiguous(), j.contiguous()]
        inputs += as_kernel_inputs(dtype, scale)
        ctx.save_for_backward(*inputs)
        ctx.dtypes = [t.dtype for t in (target, source, geometry, weight, scale)]
        return ops.pair_layer_forward(*inputs).to(out_dtype)

    @staticmethod
    @once_differentiable
    def backward(ctx, grad: Tensor):
        inputs = ctx.saved_tensors
        gt, gs, gg, gw, gscale = ops.pair_layer_backward(
            *inputs, grad.to(inputs[0].dtype).contiguous(), ctx.needs_input_grad[2]
        )
        gt, gs, gg, gw, gscale = (g.to(dtype) for g, dtype in zip((gt, gs, gg, gw, gscale), ctx.dtypes))
        return gt, gs, gg if ctx.needs_input_grad[2] else None, gw, None, None, gscale


class FusedAttention(torch.autograd.Function):
    """Multi-head scaled dot-product attention in the projections' layout: ``query [Nq, Lq, D]``, ``key,
    value [B, Lk, D]`` (``heads`` heads of ``D / heads`` channels), ``keep [B, Lk]`` bool or None (False:
    a masked key), ``rows``: the query rows of each key row as offsets ``[B + 1]`` (the agents of each scene,
    which attend to their scene's keys: the key gradients are summed per scene), or None for one query row per
    key row (``Nq = B``); returns ``[Nq, Lq, D]``, zeros for a query whose keys are all masked."""

    @staticmethod
    def forward(
        ctx, query: Tensor, key: Tensor, value: Tensor, keep: Tensor | None, heads: int, rows: Tensor | None = None
    ) -> Tensor:
        out_dtype, dtype = query.dtype, compute_dtype(query)
        q, k, v = as_kernel_inputs(dtype, query, key, value)
        keep = torch.empty(0, dtype=torch.uint8) if keep is None else keep.to(torch.uint8).contiguous()
        rows = torch.empty(0, dtype=torch.long) if rows is None else rows.contiguous()
        ctx.heads, ctx.scale = heads, (q.size(-1) // heads) ** -0.5
        out, prob = ops.attention_forward(q, k, v, keep, rows, heads, ctx.scale)
        ctx.save_for_backward(q, k, v, keep, rows, prob)
        ctx.dtypes = query.dtype, key.dtype, value.dtype
        return out.to(out_dtype)

    @staticmethod
    @once_differentiable
    def backward(ctx, grad: Tensor):
        q, k, v, keep, rows, prob = ctx.saved_tensors
        grad = grad.to(q.dtype).contiguous()
        grads = ops.attention_backward(q, k, v, keep, rows, prob, grad, ctx.heads, ctx.scale)
        return (*(g.to(dtype) for g, dtype in zip(grads, ctx.dtypes)), None, None, None)
