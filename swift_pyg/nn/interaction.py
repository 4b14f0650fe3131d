"""Interaction reasoning: the three interaction channels fused over L layers into interaction features F_i."""

from __future__ import annotations

import torch
from torch import Tensor, nn
from torch_geometric.nn import MLP
from torch_geometric.typing import Adj, OptTensor

from ..edges import edges_of
from .conv import CoInfluencedConv, CoInfluencingConv, DirectInteractionConv
from .conv.adjacency import merge_duplicates

FUSIONS = ("concat", "add", "attention")


class MultiRelationalConv(nn.Module):
    r"""One layer of the paper's interaction reasoning:
    :math:`V^{(l+1)} = f_\Theta(H_p^{(l)}, H_i^{(l)}, H_t^{(l)})` with the three channels of
    :class:`DirectInteractionConv`, :class:`CoInfluencedConv` and :class:`CoInfluencingConv`.

    Fusions :math:`f_\Theta`: ``"concat"`` (a linear map of the concatenation, default), ``"add"`` (sum),
    ``"attention"`` (per-node softmax weights over the channels from a learned score, as in HAN's
    semantic attention). ``pairwise=True`` keeps only the direct channel (the paper's "without IR").

    Shapes:
        - input: node features ``[N, in_channels]``, ``edge_index [2, E]`` and ``edge_weight [E]`` (optional), or a
          sparse ``adj_t [N, N]`` (entry ``[i, j]``: the weight of ``j -> i``; ``torch.sparse`` or ``SparseTensor``)
        - output: fused features ``[N, out_channels]`` and the channels ``[N, C, out_channels]`` (C = 3 or 1)
    """

    def __init__(
        self, in_channels: int, out_channels: int, fusion: str = "concat", pairwise: bool = False, cached: bool = False
    ):
        super().__init__()
        if fusion not in FUSIONS:
            raise ValueError(f"fusion must be one of {FUSIONS}, got {fusion!r}")
        self.fusion, self.pairwise = fusion, pairwise
        kinds = (DirectInteractionConv,) if pairwise else (DirectInteractionConv, CoInfluencedConv, CoInfluencingConv)
        self.convs = nn.ModuleList(kind(in_channels, out_channels, cached=cached) for kind in kinds)
        self.fuse = nn.Linear(len(kinds) * out_channels, out_channels) if fusion == "concat" else None
        self.score = (
            nn.Sequential(nn.Linear(out_channels, out_channels), nn.Tanh(), nn.Linear(out_channels, 1, bias=False))
            if fusion == "attention"
            else None
        )
        self.reset_parameters()

    def reset_parameters(self):
        for module in self.modules():
            if module is not self and hasattr(module, "reset_parameters"):
                module.reset_parameters()

    def prepare(self, edge_index: Tensor, edge_weight: OptTensor, num_nodes: int) -> list[tuple]:
        """Each channel's propagation plan, to compute once and pass to several layers on the same graph (the
        duplicate edges merged once for all channels)."""
        edge_index, edge_weight = merge_duplicates(edge_index, edge_weight, num_nodes)
        return [conv.prepare(edge_index, edge_weight, num_nodes, merged=True) for conv in self.convs]

    def forward(
        self, x: Tensor, edge_index: Adj, edge_weight: OptTensor = None, plans: list[tuple] | None = None
    ) -> tuple[Tensor, Tensor]:
        plans = self.prepare(*edges_of(edge_index, edge_weight), x.size(0)) if plans is None else plans
        channels = torch.stack(
            [conv.forward_prepared(x, plan) for conv, plan in zip(self.convs, plans, strict=True)], 1
        )
        if self.fusion == "concat":
            fused = self.fuse(channels.flatten(1))
        elif self.fusion == "add":
            fused = channels.sum(1)
        else:
            weights = self.score(channels).softmax(1)  # [N, C, 1]
            fused = (weights * channels).sum(1)
        return fused, channels

    def __repr__(self) -> str:
        return (
            f"{type(self).__name__}({self.convs[0].in_channels}, {self.convs[0].out_channels}, "
            f"fusion={self.fusion!r}, pairwise={self.pairwise})"
        )


class InteractionReasoning(nn.Module):
    r"""L layers of :class:`MultiRelationalConv` (ReLU between them) and the decoding MLP of the paper:

    .. math:: \mathcal{F}_i = \phi_\mathrm{MLP}(H_p, H_i, H_t)

    of the last layer's channels.

    Args:
        in_channels, hidden_channels, out_channels: feature sizes.
        num_layers: L.
        fusion: see :class:`MultiRelationalConv`.
        pairwise: direct interactions only (ablation "without IR").
        dropout: between layers.

    Shapes:
        - input: node features ``[N, in_channels]``, ``edge_index [2, E]`` and ``edge_weight [E]`` (optional), or a
          sparse ``adj_t [N, N]`` (entry ``[i, j]``: the weight of ``j -> i``; ``torch.sparse`` or ``SparseTensor``)
        - output: interaction features ``[N, out_channels]``
    """

    def __init__(
        self,
        in_channels: int,
        hidden_channels: int,
        out_channels: int,
        num_layers: int = 2,
        fusion: str = "concat",
        pairwise: bool = False,
        dropout: float = 0.0,
    ):
        super().__init__()
        if num_layers < 1:
            raise ValueError("num_layers must be at least 1")
        sizes = [in_channels] + [hidden_channels] * num_layers
        # The last layer's channels go to the decoder, so it needs no fusion parameters ("add").
        fusions = [fusion] * (num_layers - 1) + ["add"]
        self.layers = nn.ModuleList(
            MultiRelationalConv(a, b, f, pairwise) for a, b, f in zip(sizes[:-1], sizes[1:], fusions, strict=True)
        )
        channels = 1 if pairwise else 3
        self.decoder = MLP([channels * hidden_channels, hidden_channels, out_channels], norm=None)
        self.dropout = nn.Dropout(dropout)

    def reset_parameters(self):
        for layer in self.layers:
            layer.reset_parameters()
        self.decoder.reset_parameters()

    def forward(self, x: Tensor, edge_index: Adj, edge_weight: OptTensor = None) -> Tensor:
        # The propagation plans depend on the edges only: build them once for all layers.
        edge_index, edge_weight = edges_of(edge_index, edge_weight)
        plans = self.layers[0].prepare(edge_index, edge_weight, x.size(0))
        for i, layer in enumerate(self.layers):
            x, channels = layer(x, edge_index, edge_weight, plans)
            if i < len(self.layers) - 1:
                x = self.dropout(x.relu())
        return self.decoder(channels.flatten(1))
