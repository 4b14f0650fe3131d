r"""The three stages of the paper's Trajectory Generation (Static Encoder, Dynamic Encoder, Hybrid Decoder,
Eqs. hybrid1-hybrid3):
:class:`StaticEncoder`, :class:`DynamicEncoder` and :class:`HybridDecoder`, each usable on its own.

They work on per-agent query sequences: ``[N, H, D]`` over the history steps (static queries) or ``[N, K, D]``
over the K modes (dynamic and hybrid queries), with scene-level keys ``[B, M, D]`` (lanes, or the scene's
agents) laid out by :func:`swift_pyg.dense.dense_batch` and ``batch [N]`` naming each agent's scene.
"""

from __future__ import annotations

import torch
from torch import Tensor, nn

from .attention import AttentionBlock
from .mamba import BiMamba

#: How :class:`HybridDecoder` fuses the dynamic and static queries (the paper's fusion ablation).
DECODER_FUSIONS = ("attention", "concat", "add")


class StaticEncoder(nn.Module):
    r"""The paper's static encoder:

    .. math:: Q_s = \phi_{BM}\big(\phi_A(Q_s + PE, \mathcal{F}_r, \mathcal{F}_r)\big)

    with road features :math:`\mathcal{F}_r` (lanes, or the interaction features :math:`\mathcal{F}_i` of
    the scene's agents in the map-free setting). PE goes on the history queries only: :math:`\mathcal{F}_r`
    is a set, and PE over its arbitrary order would make predictions depend on the order of the agents.

    Args:
        channels: D; heads, ffn: of :class:`AttentionBlock`; d_state, expand: of :class:`BiMamba`.

    Shapes:
        - input: queries ``[N, H, D]``, ``mask [N, H]``, keys ``[B, M, D]``, ``key_mask [B, M]``,
          ``batch [N]``
        - output: ``[N, H, D]``
    """

    def __init__(self, channels: int, heads: int = 4, ffn: int = 0, d_state: int = 8, expand: int = 1):
        super().__init__()
        self.attention = AttentionBlock(channels, heads=heads, ffn=ffn, key_positional=False)
        self.mamba = BiMamba(channels, d_state=d_state, expand=expand)

    def reset_parameters(self):
        self.attention.reset_parameters()
        self.mamba.reset_parameters()

    def forward(self, query: Tensor, mask: Tensor, keys: Tensor, key_mask: Tensor, batch: Tensor) -> Tensor:
        return self.mamba(self.attention(query, keys, key_mask, batch), mask)


class DynamicEncoder(nn.Module):
    r"""The paper's dynamic encoder: the K mode queries of each agent attend to the scene's interaction
    features, then to each other:

    .. math::
        Q_d = \phi_A(Q_d, \mathcal{F}_i, \mathcal{F}_i), \qquad
        Q_d = \phi_A(Q_d + PE, Q_d + PE, Q_d)

    (no PE on the cross-attention's keys: the scene's agents are a set).

    Shapes:
        - input: mode queries ``[N, K, D]``, keys ``[B, M, D]``, ``key_mask [B, M]``, ``batch [N]``
        - output: ``[N, K, D]``
    """

    def __init__(self, channels: int, heads: int = 4, ffn: int = 0):
        super().__init__()
        self.cross = AttentionBlock(channels, heads=heads, ffn=ffn, query_positional=False, key_positional=False)
        self.self_attention = AttentionBlock(channels, heads=heads, ffn=ffn)

    def reset_parameters(self):
        self.cross.reset_parameters()
        self.self_attention.reset_parameters()

    def forward(self, query: Tensor, keys: Tensor, key_mask: Tensor, batch: Tensor) -> Tensor:
        return self.self_attention(self.cross(query, keys, key_mask, batch))


class HybridDecoder(nn.Module):
    r"""The paper's hybrid decoder (Eqs. hybrid1-hybrid3):

    .. math::
        Q_h = \phi_A\big(f(Q_d, Q_s)\big) \;\text{(hybrid1, hybrid2)}, \qquad
        \mathcal{F}_m = \phi_{BM}(Q_h \oplus Q_s \oplus Q_d)\big|_{\text{mode positions}}

    where the fusion :math:`f` is ``attention`` (the paper's :math:`\phi_A(Q_d, Q_s, Q_s)`), ``concat``
    (:math:`W [Q_d; q_s]`) or ``add`` (:math:`Q_d + q_s`), with :math:`q_s` the static query at t0 (``Q_s``
    is a sequence over the history, ``Q_d`` one query per mode). The bidirectional Mamba reads the
    concatenation and returns its first K positions.

    No positional encoding, as eqs. hybrid1 and hybrid2 write :math:`\phi_A`: the modes are a set, and the
    static queries already went through the history's Mamba scans.

    Args:
        channels: D; modes: K; fusion: one of :data:`DECODER_FUSIONS`; heads, ffn, d_state, expand: as
            :class:`StaticEncoder`.

    Shapes:
        - input: dynamic queries ``[N, K, D]``, static queries ``[N, H, D]``, their ``mask [N, H]`` (t0, the
          last step, observed)
        - output: mode features :math:`\mathcal{F}_m` ``[N, K, D]``
    """

    def __init__(
        self,
        channels: int,
        modes: int,
        fusion: str = "attention",
        heads: int = 4,
        ffn: int = 0,
        d_state: int = 8,
        expand: int = 1,
    ):
        super().__init__()
        if fusion not in DECODER_FUSIONS:
            raise ValueError(f"HybridDecoder fusion must be one of {DECODER_FUSIONS}, got {fusion!r}")
        self.modes, self.fusion = modes, fusion
        if fusion == "attention":
            self.cross = AttentionBlock(channels, heads=heads, ffn=ffn, query_positional=False, key_positional=False)
        elif fusion == "concat":
            self.concat = nn.Linear(2 * channels, channels)
        self.self_attention = AttentionBlock(channels, heads=heads, ffn=ffn, query_positional=False)
        self.mamba = BiMamba(channels, d_state=d_state, expand=expand)

    def reset_parameters(self):
        for module in self.children():
            module.reset_parameters()

    def fuse(self, q_d: Tensor, q_s: Tensor, mask: Tensor) -> Tensor:
        """The hybrid query before its self-attention: ``[N, K, D]``."""
        if self.fusion == "attention":
            return self.cross(q_d, q_s, mask)
        q_s0 = q_s[:, -1:].expand_as(q_d)  # t0 is always observed
        return self.concat(torch.cat((q_d, q_s0), -1)) if self.fusion == "concat" else q_d + q_s0

    def forward(self, q_d: Tensor, q_s: Tensor, mask: Tensor) -> Tensor:
        q_h = self.self_attention(self.fuse(q_d, q_s, mask))
        joint = torch.cat((q_h, q_s, q_d), 1)
        modes = torch.ones_like(mask[:, :1]).expand(-1, self.modes)
        return self.mamba(joint, torch.cat((modes, mask, modes), 1), first=self.modes)
