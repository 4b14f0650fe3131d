"""Multi-head attention with sinusoidal positional encoding, the paper's phi_A."""
from __future__ import annotations

import math

import torch
from torch import Tensor, nn


def positional_encoding(length: int, d_model: int, device=None, dtype=torch.float) -> Tensor:
    r"""Sinusoidal PE of Vaswani et al.: :math:`PE_{t, 2i} = \sin(t / 10000^{2i/d})`,
    :math:`PE_{t, 2i+1} = \cos(t / 10000^{2i/d})`; ``[length, d_model]``."""
    position = torch.arange(length, device=device, dtype=dtype)[:, None]
    freq = torch.exp(torch.arange(0, d_model, 2, device=device, dtype=dtype) * (-math.log(10000.0) / d_model))
    pe = torch.zeros(length, d_model, device=device, dtype=dtype)
    pe[:, 0::2] = torch.sin(position * freq)
    pe[:, 1::2] = torch.cos(position * freq)[:, : d_model // 2]
    return pe


class AttentionBlock(nn.Module):
    r"""Attention with positional encoding and a residual feed-forward block:

    .. math::
        Y = \mathrm{LN}(Q + \mathrm{MHA}(Q + PE, K + PE, V)), \qquad
        \mathrm{out} = \mathrm{LN}(Y + \mathrm{FFN}(Y)).

    Self-attention when ``key`` is omitted. ``key_mask`` marks valid keys (False = padding); a query with
    no valid key gets zeros from the attention.

    Args:
        d_model: feature size; heads: attention heads; dropout: on attention weights and the FFN;
        positional: add PE to queries and keys (sequences); False for sets (e.g. agents).

    Shapes:
        - input: ``query [B, Lq, D]``, ``key [B, Lk, D]`` (optional), ``key_mask [B, Lk]`` (optional)
        - output: ``[B, Lq, D]``
    """

    def __init__(self, d_model: int, heads: int = 4, dropout: float = 0.0, positional: bool = True):
        super().__init__()
        self.positional = positional
        self.attention = nn.MultiheadAttention(d_model, heads, dropout=dropout, batch_first=True)
        self.norm1, self.norm2 = nn.LayerNorm(d_model), nn.LayerNorm(d_model)
        self.ffn = nn.Sequential(nn.Linear(d_model, 4 * d_model), nn.GELU(), nn.Dropout(dropout),
                                 nn.Linear(4 * d_model, d_model))

    def forward(self, query: Tensor, key: Tensor | None = None, key_mask: Tensor | None = None) -> Tensor:
        key = query if key is None else key
        q, k = query, key
        if self.positional:
            q = q + positional_encoding(q.size(1), q.size(2), q.device, q.dtype)
            k = k + positional_encoding(k.size(1), k.size(2), k.device, k.dtype)
        padding = None if key_mask is None else ~key_mask
        if padding is not None:
            empty = padding.all(1)
            padding = padding.clone()
            padding[empty] = False  # avoid NaN rows; their output is zeroed below
        attended, _ = self.attention(q, k, key, key_padding_mask=padding, need_weights=False)
        if key_mask is not None:
            attended = attended * (~empty)[:, None, None]
        y = self.norm1(query + attended)
        return self.norm2(y + self.ffn(y))
