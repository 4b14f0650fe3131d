"""The fused kernels of the model as ``torch.library`` custom operators (namespace ``swift_pyg``), each with a fake
implementation that gives its outputs' shapes, so that ``torch.compile`` traces through the autograd functions
of :mod:`swift_pyg.nn.fused` instead of breaking its graph at every call. They call the compiled extension
(:func:`swift_pyg.kernels.load`); callers use them only where :func:`swift_pyg.kernels.available`. The backward
operators write some gradients into the buffers they are given (``mutates_args``), as the kernels do."""

from __future__ import annotations

from torch import Tensor
from torch.library import custom_op

from . import load


def _empty(like: Tensor, *shape: int) -> Tensor:
    return like.new_empty(shape or like.shape)


@custom_op("swift_pyg::selective_scan_forward", mutates_args=())
def selective_scan_forward(
    u: Tensor, delta: Tensor, A: Tensor, B: Tensor, C: Tensor, D: Tensor, z: Tensor | None, delta_bias: Tensor,
    mask: Tensor, delta_softplus: bool, reverse: bool,
) -> Tensor:  # fmt: skip
    return load().selective_scan_forward(u, delta, A, B, C, D, z, delta_bias, mask, delta_softplus, reverse)


@selective_scan_forward.register_fake
def _(u, delta, A, B, C, D, z, delta_bias, mask, delta_softplus, reverse):
    return _empty(u)


@custom_op("swift_pyg::selective_scan_backward", mutates_args=("gB", "gC", "gz"))
def selective_scan_backward(
    u: Tensor, delta: Tensor, A: Tensor, B: Tensor, C: Tensor, D: Tensor, z: Tensor | None, delta_bias: Tensor,
    mask: Tensor, delta_softplus: bool, reverse: bool, gy: Tensor, gB: Tensor, gC: Tensor, gz: Tensor | None,
) -> tuple[Tensor, Tensor, Tensor, Tensor, Tensor]:  # fmt: skip
    """``(gu, gdelta, gA, gD, gdelta_bias)``; the gradients of B, C and z are written into ``gB``, ``gC``, ``gz``."""
    grads = load().selective_scan_backward(
        u, delta, A, B, C, D, z, delta_bias, mask, delta_softplus, reverse, gy, gB, gC, gz
    )
    return tuple(grads)


@selective_scan_backward.register_fake
def _(u, delta, A, B, C, D, z, delta_bias, mask, delta_softplus, reverse, gy, gB, gC, gz):
    # the kernel sums gA as [N, E] and returns its transpose, a [E, N] view with strides (1, E)
    return _empty(u), _empty(u), _empty(A, A.size(1), A.size(0)).t(), _empty(D), _empty(delta_bias)


@custom_op("swift_pyg::causal_conv_silu_forward", mutates_args=())
def causal_conv_silu_forward(u: Tensor, weight: Tensor, bias: Tensor, reverse: bool) -> Tensor:
    return load().causal_conv_silu_forward(u, weight, bias, reverse)


@causal_conv_silu_forward.register_fake
def _(u, weight, bias, reverse):
    return _empty(u)


@custom_op("swift_pyg::causal_conv_silu_backward", mutates_args=("gu",))
def causal_conv_silu_backward(
    u: Tensor, weight: Tensor, bias: Tensor, reverse: bool, grad: Tensor, gu: Tensor
) -> tuple[Tensor, Tensor]:
    """``(gweight, gbias)``; the gradient of ``u`` is written into ``gu``."""
    return tuple(load().causal_conv_silu_backward(u, weight, bias, reverse, grad, gu))


@causal_conv_silu_backward.register_fake
def _(u, weight, bias, reverse, grad, gu):
    return _empty(weight), _empty(bias)


@custom_op("swift_pyg::pair_layer_forward", mutates_args=())
def pair_layer_forward(T: Tensor, S: Tensor, G: Tensor, W: Tensor, i: Tensor, j: Tensor, scale: Tensor) -> Tensor:
    return load().pair_layer_forward(T, S, G, W, i, j, scale)


@pair_layer_forward.register_fake
def _(T, S, G, W, i, j, scale):
    return _empty(T, i.size(0), T.size(1))


@custom_op("swift_pyg::pair_layer_backward", mutates_args=())
def pair_layer_backward(
    T: Tensor, S: Tensor, G: Tensor, W: Tensor, i: Tensor, j: Tensor, scale: Tensor, grad: Tensor, geometry_grad: bool
) -> tuple[Tensor, Tensor, Tensor, Tensor, Tensor]:
    return tuple(load().pair_layer_backward(T, S, G, W, i, j, scale, grad, geometry_grad))


@pair_layer_backward.register_fake
def _(T, S, G, W, i, j, scale, grad, geometry_grad):
    return _empty(T), _empty(S), _empty(G, G.size(0) if geometry_grad else 0, G.size(1)), _empty(W), _empty(scale)


def padded_keys(keys: int) -> int:
    """The key slots of the attention kernel's probabilities: the keys padded to a multiple of 16."""
    return (keys + 15) // 16 * 16


@custom_op("swift_pyg::attention_forward", mutates_args=())
def attention_forward(
    q: Tensor, k: Tensor, v: Tensor, keep: Tensor, rows: Tensor, heads: int, scale: float
) -> tuple[Tensor, Tensor]:
    """``(out [Nq, Lq, D], prob [Nq, heads, Lq, Lk padded])``; ``rows``: each key row's query rows as offsets
    ``[B + 1]`` (empty: one query row per key row)."""
    return tuple(load().attention_forward(q, k, v, keep, rows, heads, scale))


@attention_forward.register_fake
def _(q, k, v, keep, rows, heads, scale):
    return _empty(q), _empty(q, q.size(0), heads, q.size(1), padded_keys(k.size(1)))


@custom_op("swift_pyg::attention_backward", mutates_args=())
def attention_backward(
    q: Tensor, k: Tensor, v: Tensor, keep: Tensor, rows: Tensor, prob: Tensor, grad: Tensor, heads: int, scale: float
) -> tuple[Tensor, Tensor, Tensor]:
    return tuple(load().attention_backward(q, k, v, keep, rows, prob, grad, heads, scale))


@attention_backward.register_fake
def _(q, k, v, keep, rows, prob, grad, heads, scale):
    return _empty(q), _empty(k), _empty(v)


__all__ = [
    "attention_backward",
    "attention_forward",
    "causal_conv_silu_backward",
    "causal_conv_silu_forward",
    "pair_layer_backward",
    "pair_layer_forward",
    "selective_scan_backward",
    "selective_scan_forward",
]
