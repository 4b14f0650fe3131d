"""Map encoder: lane centerline polylines -> road features F_r, with message passing over a lane graph."""

from __future__ import annotations

import torch
from torch import Tensor, nn
from torch_geometric.nn import MLP

from ..edges import radius_edges
from .conv import DirectInteractionConv


class MapEncoder(nn.Module):
    r"""Road features :math:`\mathcal{F}_r` from lane polylines.

    Each lane's points (position and direction to the next point) pass a shared MLP and a masked max-pool
    (PointNet-style, as in VectorNet); then ``num_layers`` residual :class:`DirectInteractionConv` layers
    propagate over the lane graph: ``lane_edges`` if given (e.g. successor / adjacency relations, edge
    j -> i), else every pair of lanes of a scene whose centroids lie within ``radius`` metres.

    Shapes:
        - input: ``lane_pos [L, P, 2]``, ``lane_mask [L, P]``, ``lane_batch [L]`` (scene of each lane, e.g.
          a PyG batch's ``lane_pos_batch`` with ``follow_batch=["lane_pos"]``), ``lane_edges [2, E]`` (optional)
        - output: ``[L, hidden]``
    """

    def __init__(self, hidden: int = 64, num_layers: int = 2, radius: float = 30.0):
        super().__init__()
        self.radius = radius
        self.points = MLP([4, hidden, hidden], norm=None)
        self.convs = nn.ModuleList(DirectInteractionConv(hidden, hidden) for _ in range(num_layers))
        self.norms = nn.ModuleList(nn.LayerNorm(hidden) for _ in range(num_layers))

    def reset_parameters(self):
        self.points.reset_parameters()
        for conv, norm in zip(self.convs, self.norms, strict=True):
            conv.reset_parameters()
            norm.reset_parameters()

    def forward(
        self, lane_pos: Tensor, lane_mask: Tensor, lane_batch: Tensor, lane_edges: Tensor | None = None
    ) -> Tensor:
        direction = torch.zeros_like(lane_pos)  # to the next point of the lane, where both are valid
        both = lane_mask[:, 1:] & lane_mask[:, :-1]
        direction[:, :-1] = (lane_pos[:, 1:] - lane_pos[:, :-1]) * both.unsqueeze(-1)
        feats = self.points(torch.cat((lane_pos, direction), -1))  # [L, P, hidden]
        feats = feats.masked_fill(~lane_mask.unsqueeze(-1), float("-inf")).amax(1)
        h = torch.nan_to_num(feats, neginf=0.0)  # lanes without points -> 0
        if lane_edges is None:
            count = lane_mask.sum(1, keepdim=True).clamp(min=1)
            centroid = (lane_pos * lane_mask.unsqueeze(-1)).sum(1) / count
            lane_edges = radius_edges(centroid, lane_batch, self.radius)
        for conv, norm in zip(self.convs, self.norms, strict=True):
            h = norm(h + conv(h, lane_edges).relu())
        return h
