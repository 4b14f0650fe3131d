r"""Selective state-space (Mamba) blocks in pure PyTorch, and their bidirectional form (BiMamba).

A Mamba block (Gu & Dao, 2023) maps a sequence ``[B, L, D]`` through an input projection to ``(u, z)``,
a causal depthwise convolution and SiLU on ``u``, input-dependent step sizes and matrices
:math:`\Delta_t, B_t, C_t`, and the selective scan

.. math::
    h_t = \exp(\Delta_t A)\, h_{t-1} + \Delta_t B_t\, u_t, \qquad y_t = C_t h_t + D u_t,

gated by :math:`\mathrm{SiLU}(z_t)` and projected back to ``D``. Masked (padded) steps get
:math:`\Delta_t = 0`: the state passes them unchanged and they add nothing, so their inputs cannot change
any output. Three implementations, picked by :func:`selective_scan`: ``mamba_ssm``'s fused kernel on CUDA
when that package is installed; on the CPU the fused kernels of :mod:`swift_pyg.nn.fused`; otherwise
(and as the reference) PyTorch operations one step at a time (trajectories are short, 16-50 steps).
"""

from __future__ import annotations

import math

import torch
import torch.nn.functional as F
from torch import Tensor, nn

from .. import kernels
from .fused import FusedMambaInner, FusedScan

try:  # the fused CUDA kernel, when installed
    from mamba_ssm.ops.selective_scan_interface import selective_scan_fn as _cuda_scan
except Exception:  # noqa: BLE001 - any import failure means "not available"
    _cuda_scan = None


def selective_scan(
    u: Tensor,
    delta: Tensor,
    A: Tensor,
    B: Tensor,
    C: Tensor,
    D: Tensor,
    z: Tensor | None = None,
    delta_bias: Tensor | None = None,
    mask: Tensor | None = None,
    delta_softplus: bool = False,
    reverse: bool = False,
) -> Tensor:
    """The recurrence of the module docstring, with the options of ``mamba_ssm``'s ``selective_scan_fn``:
    step sizes ``softplus(delta + delta_bias)`` (``delta_softplus``; else ``delta + delta_bias``), output
    gated by ``SiLU(z)``; a step ``mask`` (False: the state passes unchanged, the output is zero); and
    ``reverse``: the recurrence runs from the last step to the first (the scan of the time-flipped inputs,
    flipped back).

    Shapes: ``u, delta, z [Bt, L, E]``, ``A [E, N]``, ``B, C [Bt, L, N]``, ``D, delta_bias [E]``,
    ``mask [Bt, L]`` bool; returns ``y [Bt, L, E]``."""
    if kernels.available(u, reduced_precision=True):
        return FusedScan.apply(u, delta, A, B, C, D, z, delta_bias, mask, delta_softplus, reverse)
    if reverse:  # the other implementations run forward in time
        flip = lambda v: None if v is None else v.flip(1)  # noqa: E731
        return selective_scan(
            flip(u), flip(delta), A, flip(B), flip(C), D, flip(z), delta_bias, flip(mask), delta_softplus
        ).flip(1)
    if _cuda_scan is not None and u.is_cuda:
        if mask is not None:  # mamba_ssm has no mask: step sizes and inputs masked here
            u, delta = _step_inputs(u, delta, delta_bias, mask, delta_softplus)
            delta_bias, delta_softplus = None, False
        t = lambda v: None if v is None else v.transpose(1, 2).contiguous()  # noqa: E731 - [Bt, E, L] layout
        y = _cuda_scan(t(u), t(delta), A, t(B), t(C), D.float(), t(z), delta_bias, delta_softplus).transpose(1, 2)
        return y if mask is None else y * mask.unsqueeze(-1)
    return torch_selective_scan(u, delta, A, B, C, D, z, delta_bias, mask, delta_softplus)


def _step_inputs(
    u: Tensor, delta: Tensor, delta_bias: Tensor | None, mask: Tensor | None, delta_softplus: bool
) -> tuple[Tensor, Tensor]:
    """``(u, delta)`` as the recurrence reads them: bias, softplus, and zero at masked steps."""
    if delta_bias is not None:
        delta = delta + delta_bias
    if delta_softplus:
        delta = F.softplus(delta)
    if mask is not None:
        keep = mask.unsqueeze(-1).to(u.dtype)
        u, delta = u * keep, delta * keep
    return u, delta


def torch_selective_scan(
    u: Tensor,
    delta: Tensor,
    A: Tensor,
    B: Tensor,
    C: Tensor,
    D: Tensor,
    z: Tensor | None = None,
    delta_bias: Tensor | None = None,
    mask: Tensor | None = None,
    delta_softplus: bool = False,
) -> Tensor:
    """:func:`selective_scan` in PyTorch operations, one step at a time (any device, double backward)."""
    u, delta = _step_inputs(u, delta, delta_bias, mask, delta_softplus)
    h = u.new_zeros(u.size(0), u.size(2), A.size(1))  # [Bt, E, N], one step at a time
    du = delta * u
    ys = []
    for t in range(u.size(1)):
        h = torch.exp(delta[:, t, :, None] * A) * h + du[:, t, :, None] * B[:, t, None, :]
        ys.append(torch.einsum("ben,bn->be", h, C[:, t]))
    y = torch.stack(ys, 1) + u * D
    if z is not None:
        y = y * F.silu(z)
    return y if mask is None else y * mask.unsqueeze(-1)


class Mamba(nn.Module):
    r"""One Mamba block (see the module docstring).

    Args:
        d_model: feature size D.
        d_state: state size N per channel.
        d_conv: width of the causal depthwise convolution.
        expand: inner width E = ``expand * d_model``.
        reverse: run from the last step to the first (convolution and scan), as the block would over the
            time-flipped sequence, without flipping anything.

    Shapes:
        - input: ``x [B, L, D]``, ``mask [B, L]`` bool (optional; False = padding)
        - output: ``[B, L, D]`` (zero at masked steps)
    """

    def __init__(self, d_model: int, d_state: int = 16, d_conv: int = 4, expand: int = 2, reverse: bool = False):
        super().__init__()
        self.reverse = reverse
        inner = expand * d_model
        self.dt_rank = math.ceil(d_model / 16)
        self.in_proj = nn.Linear(d_model, 2 * inner, bias=False)
        self.conv = nn.Conv1d(inner, inner, d_conv, groups=inner, padding=d_conv - 1)
        self.x_proj = nn.Linear(inner, self.dt_rank + 2 * d_state, bias=False)
        self.dt_proj = nn.Linear(self.dt_rank, inner)
        self.A_log = nn.Parameter(torch.empty(inner, d_state))
        self.D = nn.Parameter(torch.empty(inner))
        self.out_proj = nn.Linear(inner, d_model, bias=False)
        self.d_state = d_state
        self.reset_parameters()

    def reset_parameters(self):
        for module in (self.in_proj, self.conv, self.x_proj, self.dt_proj, self.out_proj):
            module.reset_parameters()
        with torch.no_grad():  # S4D-real initialisation and step sizes in [1e-3, 1e-1], as in Mamba
            self.A_log.copy_(torch.log(torch.arange(1, self.d_state + 1, dtype=torch.float)).expand_as(self.A_log))
            self.D.fill_(1.0)
            dt = torch.exp(torch.rand(self.dt_proj.bias.shape) * (math.log(0.1) - math.log(1e-3)) + math.log(1e-3))
            self.dt_proj.bias.copy_(dt + torch.log(-torch.expm1(-dt)))  # softplus^-1(dt)

    def causal_conv(self, u: Tensor) -> Tensor:
        """``self.conv`` as a sum of shifted copies, ``[B, L, E] -> [B, L, E]``: the same result as
        ``Conv1d`` over time, and faster than its depthwise kernel on the CPU (``benchmarks/kernels.py``)."""
        width, length = self.conv.kernel_size[0], u.size(1)
        padded, weight = F.pad(u, (0, 0, width - 1, 0)), self.conv.weight.squeeze(1)  # [E, width]
        out = torch.addcmul(self.conv.bias, padded[:, :length], weight[:, 0])
        for k in range(1, width):
            out = torch.addcmul(out, padded[:, k : k + length], weight[:, k])
        return out

    def forward(self, x: Tensor, mask: Tensor | None = None) -> Tensor:
        x = x if mask is None else x * mask.unsqueeze(-1)
        return self.out_proj(self.gated_scan(x, mask))  # zero at masked steps: y is, and out_proj has no bias

    def gated_scan(self, x: Tensor, mask: Tensor | None = None) -> Tensor:
        """The block before ``out_proj``: the gated scan output ``[B, L, E]`` (zero at masked steps) of
        ``x`` that is already zero at masked steps."""
        xz, A = self.in_proj(x), -torch.exp(self.A_log.float())
        if kernels.available(xz, reduced_precision=True):
            return FusedMambaInner.apply(
                xz,
                self.conv.weight.squeeze(1),
                self.conv.bias,
                self.x_proj.weight,
                self.dt_proj.weight,
                self.dt_proj.bias,
                A,
                self.D,
                mask,
                self.reverse,
            )
        u, z = xz.chunk(2, -1)
        u = F.silu(self.causal_conv(u.flip(1)).flip(1) if self.reverse else self.causal_conv(u))
        dt, B, C = self.x_proj(u).split((self.dt_rank, self.d_state, self.d_state), -1)
        return selective_scan(
            u,
            F.linear(dt, self.dt_proj.weight),
            A,
            B,
            C,
            self.D,
            z=z,
            delta_bias=self.dt_proj.bias,
            mask=mask,
            delta_softplus=True,
            reverse=self.reverse,
        )


class BiMamba(nn.Module):
    r"""Bidirectional Mamba: one :class:`Mamba` block over the sequence and one over its reverse, merged
    by a linear map of their concatenation, with a residual connection and layer norm (masked steps are
    transparent to both scans, wherever they are):

    .. math::
        \mathrm{LN}\big(x + W [\,\overrightarrow{\mathrm{M}}(x);\
            \mathrm{flip}(\overleftarrow{\mathrm{M}}(\mathrm{flip}(x)))\,]\big)

    Args:
        d_model, d_state, d_conv, expand: of :class:`Mamba`.
        directions: 2, or 1 for the forward scan alone (:math:`\mathrm{LN}(x + W \overrightarrow{\mathrm{M}}(x))`),
            for a caller that reads only the last step: there the backward scan has seen that step alone,
            and its state matrix would get no gradient.

    Shapes:
        - input: ``x [B, L, D]``, ``mask [B, L]`` bool (optional; False = missing step)
        - output: ``[B, L, D]`` (``[B, first, D]`` with ``first``)
    """

    def __init__(self, d_model: int, d_state: int = 16, d_conv: int = 4, expand: int = 2, directions: int = 2):
        super().__init__()
        if directions not in (1, 2):
            raise ValueError(f"BiMamba: directions must be 1 or 2, got {directions}")
        self.forward_block = Mamba(d_model, d_state, d_conv, expand)
        self.backward_block = Mamba(d_model, d_state, d_conv, expand, reverse=True) if directions == 2 else None
        self.merge = nn.Linear(directions * d_model, d_model)
        self.norm = nn.LayerNorm(d_model)

    def reset_parameters(self):
        for module in (self.forward_block, self.backward_block, self.merge, self.norm):
            if module is not None:
                module.reset_parameters()

    def forward(
        self, x: Tensor, mask: Tensor | None = None, first: int | None = None, rows: Tensor | None = None
    ) -> Tensor | tuple[Tensor, Tensor]:
        """``first``: compute only the first ``first`` output steps (the same values as the full output's);
        the forward scan then stops there, being causal. ``rows`` (bool ``[B]``, with ``mask``): return the output
        sequences of those rows and the last step of every row instead (:meth:`with_last_steps`)."""
        if rows is not None:
            return self.with_last_steps(x, mask, rows)
        first = x.size(1) if first is None else first
        inputs = x if mask is None else x * mask.unsqueeze(-1)  # masked once for both directions
        head = None if mask is None else mask[:, :first]
        ahead = self.forward_block.gated_scan(inputs[:, :first], head)
        back = None if self.backward_block is None else self.backward_block.gated_scan(inputs, mask)[:, :first]
        return self._merged(x[:, :first], ahead, back, head)

    def with_last_steps(self, x: Tensor, mask: Tensor, rows: Tensor) -> tuple[Tensor, Tensor]:
        """The output sequences of the rows of ``rows`` (bool ``[B]``) and the last step of every row, ``([n, L, D],
        [B, D])``: the values of :meth:`forward`'s output. The backward scan's last step has seen that step alone,
        so the other rows run it on their last step only (where a caller reads every row's last step and a few
        rows' sequences: SWIFT's agents, of which it decodes the scored ones). ``forward(x, mask, rows=rows)``
        calls it, so that the module's hooks see it."""
        inputs = x * mask.unsqueeze(-1)
        ahead = self.forward_block.gated_scan(inputs, mask)
        if self.backward_block is None:
            out = self._merged(x, ahead, None, mask)
            return out[rows], out[:, -1]
        back = self.backward_block.gated_scan(inputs[rows], mask[rows])
        back_last = self.backward_block.gated_scan(inputs[:, -1:], mask[:, -1:])
        sequences = self._merged(x[rows], ahead[rows], back, mask[rows])
        return sequences, self._merged(x[:, -1:], ahead[:, -1:], back_last, mask[:, -1:])[:, 0]

    def _merged(self, x: Tensor, ahead: Tensor, back: Tensor | None, mask: Tensor | None) -> Tensor:
        """LN(x + W [out_f(ahead); out_b(back)]) from the two blocks' gated scans, zero at masked steps."""
        if back is None:
            merged = F.linear(ahead, self.merge.weight @ self.forward_block.out_proj.weight, self.merge.bias)
        else:
            # W [out_f(ahead); out_b(back)] as two products with the composed maps W_f out_f and W_b out_b: the
            # same function and gradients as the blocks' outputs merged, with one product over the sequence for
            # each direction instead of two (and none for the steps after `first`), and no concatenated copy.
            d = x.size(-1)
            merged = F.linear(ahead, self.merge.weight[:, :d] @ self.forward_block.out_proj.weight) + F.linear(
                back, self.merge.weight[:, d:] @ self.backward_block.out_proj.weight, self.merge.bias
            )
        out = self.norm(x + merged)
        return out if mask is None else out * mask.unsqueeze(-1)
