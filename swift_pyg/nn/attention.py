"""Multi-head attention with sinusoidal positional encoding, the paper's phi_A."""

from __future__ import annotations

import math

import torch
import torch.nn.functional as F
from torch import Tensor, nn

from .. import kernels
from .fused import FusedAttention


def positional_encoding(length: int, d_model: int, device=None, dtype=torch.float) -> Tensor:
    r"""Sinusoidal PE of Vaswani et al.: :math:`PE_{t, 2i} = \sin(t / 10000^{2i/d})`,
    :math:`PE_{t, 2i+1} = \cos(t / 10000^{2i/d})`; ``[length, d_model]``."""
    position = torch.arange(length, device=device, dtype=dtype)[:, None]
    freq = torch.exp(torch.arange(0, d_model, 2, device=device, dtype=dtype) * (-math.log(10000.0) / d_model))
    pe = torch.zeros(length, d_model, device=device, dtype=dtype)
    pe[:, 0::2] = torch.sin(position * freq)
    pe[:, 1::2] = torch.cos(position * freq)[:, : d_model // 2]
    return pe


#: Sequence length up to which :class:`AttentionBlock` keeps its positional encodings precomputed.
PE_STEPS = 64
#: Queries per batch row up to which :class:`AttentionBlock` runs the fused CPU kernel
#: (:class:`~swift_pyg.nn.fused.FusedAttention`): in training, and at inference on keys shared per scene, which
#: it reads in place. On keys of its own per row the kernel's forward pass alone is no faster than PyTorch's
#: flash attention, and longer query blocks are slower in both (``benchmarks/kernels.py`` compares them); so
#: flash attention serves the rest of inference and long query blocks.
FUSED_QUERIES = 32


def heads_attention(
    q: Tensor, k: Tensor, v: Tensor, padding: Tensor | None, heads: int, dropout: float = 0.0
) -> Tensor:
    """Multi-head scaled dot-product attention of projected ``q [B, Lq, D]`` against ``k, v [B, Lk, D]``
    (``padding [B, Lk]``, True = ignore) by :func:`torch.nn.functional.scaled_dot_product_attention` on
    ``[B, heads, L, D / heads]`` views; returns ``[B, Lq, D]``."""
    b, lq, d = q.shape
    split = lambda t: t.view(b, t.size(1), heads, d // heads).transpose(1, 2)  # noqa: E731
    mask = None if padding is None else ~padding[:, None, None, :]
    out = F.scaled_dot_product_attention(split(q), split(k), split(v), attn_mask=mask, dropout_p=dropout)
    return out.transpose(1, 2).reshape(b, lq, d)


def scene_rows(batch: Tensor, scenes: int) -> Tensor | None:
    """The rows of each scene as offsets ``[scenes + 1]`` where ``batch [N]`` (each row's scene) lists the
    scenes' rows one scene after another, as a PyG batch does; None otherwise."""
    if batch.numel() > 1 and not bool((batch[1:] >= batch[:-1]).all()):
        return None
    return F.pad(torch.bincount(batch, minlength=scenes).cumsum(0), (1, 0))


class AttentionBlock(nn.Module):
    r"""Attention with positional encoding and, optionally, a residual feed-forward block:

    .. math::
        Y = \mathrm{LN}(Q + \mathrm{MHA}(Q + PE, K + PE, V)), \qquad
        \mathrm{out} = \mathrm{LN}(Y + \mathrm{FFN}(Y)) \ \text{(or } Y \text{ without FFN)}.

    Self-attention when ``key`` is omitted. ``key_mask`` marks valid keys (False = padding); a query with
    no valid key gets zeros from the attention. PE is added only where the order means something
    (``query_positional`` / ``key_positional``): over time steps, never over a set such as a scene's agents
    or lanes, whose order is arbitrary (PE there would break permutation equivariance). In self-attention
    the keys are the queries and follow ``query_positional``.

    With ``batch`` the keys are **shared per scene**: ``key [B, Lk, D]`` holds scene ``b``'s keys, and query
    row ``n`` attends to the keys of scene ``batch[n]``. The result is that of ``key[batch]``; the keys are
    projected once per scene, and no scene's queries are padded to the largest scene's. The fused kernel reads a
    scene's key projections in place for all of its rows (where ``batch`` lists the scenes in turn, as a PyG
    batch does); otherwise they are gathered per query row.

    The attention is ``nn.MultiheadAttention``'s (its parameters, initialisation and state-dict keys), computed
    by :func:`heads_attention` on views of the projections: the module's own batch-first path transposes and
    copies its inputs and outputs, which costs time on the CPU. On the CPU, short query blocks (up to
    :data:`FUSED_QUERIES`) use the fused kernel instead in training, and at inference where the keys are shared
    per scene.

    Args:
        d_model: feature size; heads: attention heads; dropout: on attention weights and the FFN;
        query_positional, key_positional: add PE to the queries (their second axis) / the keys.
        ffn: width of the feed-forward block as a multiple of ``d_model`` (Transformer: 4); 0 for none.

    Shapes:
        - input: ``query [N, Lq, D]``, ``key [N, Lk, D]`` or, with ``batch [N]``, ``[B, Lk, D]``
          (optional), ``key_mask`` of ``key``'s first two axes (optional)
        - output: ``[N, Lq, D]``
    """

    def __init__(
        self,
        d_model: int,
        heads: int = 4,
        dropout: float = 0.0,
        query_positional: bool = True,
        key_positional: bool = True,
        ffn: int = 4,
    ):
        super().__init__()
        self.query_positional, self.key_positional = query_positional, key_positional
        self.attention = nn.MultiheadAttention(d_model, heads, dropout=dropout, batch_first=True)
        self.norm1 = nn.LayerNorm(d_model)
        self.ffn = (
            nn.Sequential(
                nn.Linear(d_model, ffn * d_model), nn.GELU(), nn.Dropout(dropout), nn.Linear(ffn * d_model, d_model)
            )
            if ffn
            else None
        )
        self.norm2 = nn.LayerNorm(d_model) if ffn else None
        # PE computed once for sequences up to PE_STEPS (not saved: a function of d_model)
        self.register_buffer("pe", positional_encoding(PE_STEPS, d_model), persistent=False)

    def reset_parameters(self):
        self.attention._reset_parameters()
        for module in [self.norm1] + ([] if self.ffn is None else [self.norm2, self.ffn[0], self.ffn[3]]):
            module.reset_parameters()

    def encoded(self, x: Tensor) -> Tensor:
        """``x + PE`` over the second axis of ``x [N, L, D]``."""
        length = x.size(1)
        pe = self.pe[:length] if length <= self.pe.size(0) else positional_encoding(length, x.size(2), x.device)
        return x + pe.to(x.dtype)

    def attend(
        self, query: Tensor, key: Tensor, value: Tensor, padding: Tensor | None, batch: Tensor | None = None
    ) -> Tensor:
        """``self.attention(query, key, value, key_padding_mask=padding)``: ``[B, Lq, D]`` against
        ``[B, Lk, D]`` keys and values (``padding [B, Lk]``, True = ignore); with ``batch [N]``, ``query
        [N, Lq, D]`` row ``n`` against the keys and values of row ``batch[n]``."""
        mha, d = self.attention, query.size(-1)
        weight, bias = mha.in_proj_weight, mha.in_proj_bias
        q, k, v = (
            F.linear(x, weight[part * d : (part + 1) * d], bias[part * d : (part + 1) * d])
            for part, x in enumerate((query, key, value))
        )
        dropout = mha.dropout if self.training else 0.0
        short = dropout == 0.0 and q.size(1) <= FUSED_QUERIES and kernels.available(q, reduced_precision=True)
        # The fused kernel reads each scene's keys in place for the scene's rows when they are consecutive, as in
        # a PyG batch; otherwise the keys are gathered per row (index_select: its backward is an index_add).
        rows = scene_rows(batch, k.size(0)) if short and batch is not None else None
        fused = short and (rows is not None or (torch.is_grad_enabled() and q.requires_grad))
        if batch is not None and rows is None:
            k, v = k.index_select(0, batch), v.index_select(0, batch)
            padding = None if padding is None else padding.index_select(0, batch)
        if fused:
            out = FusedAttention.apply(q, k, v, None if padding is None else ~padding, mha.num_heads, rows)
        else:
            out = heads_attention(q, k, v, padding, mha.num_heads, dropout)
        return mha.out_proj(out)

    def forward(
        self, query: Tensor, key: Tensor | None = None, key_mask: Tensor | None = None, batch: Tensor | None = None
    ) -> Tensor:
        q = self.encoded(query) if self.query_positional else query
        if key is None:
            key, k = query, q
        else:
            k = self.encoded(key) if self.key_positional else key
        padding = None if key_mask is None else ~key_mask
        if padding is not None:
            empty = padding.all(1)
            padding = padding.masked_fill(empty[:, None], False)  # avoid NaN rows; zeroed below
        attended = self.attend(q, k, key, padding, batch)
        if key_mask is not None:
            attended = attended * ~(empty if batch is None else empty[batch])[:, None, None]
        y = self.norm1(query + attended)
        return y if self.ffn is None else self.norm2(y + self.ffn(y))
