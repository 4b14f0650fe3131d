"""Adaptive graph learning: the learned interaction edges E_le, supervised by the optimized E_op."""
from __future__ import annotations

from typing import NamedTuple

import torch
import torch.nn.functional as F
from torch import Tensor, nn
from torch_geometric.nn import MLP
from torch_geometric.utils import scatter, to_dense_batch

from ..smallworld.baselines import complete_edges, radius_edges


class LearnedGraph(NamedTuple):
    """Output of :class:`AdaptiveGraphLearner`.

    ``edge_index``/``edge_weight``: E_le, the candidates kept at threshold gamma, with straight-through
    weights (1 in the forward pass, the gradient of the probability in the backward pass);
    ``candidates``/``prob``: every candidate pair and its probability.
    """

    edge_index: Tensor
    edge_weight: Tensor
    candidates: Tensor
    prob: Tensor


def _per_edge(value, batch: Tensor, index: Tensor, like: Tensor) -> Tensor:
    """A scalar or per-scene ``[B]`` value for each candidate edge (by its target's scene)."""
    value = torch.as_tensor(value, dtype=like.dtype, device=like.device)
    return value[batch[index]] if value.ndim else value.expand(index.numel())


class AdaptiveGraphLearner(nn.Module):
    r"""The paper's adaptive graph learning:

    .. math::
        \hat E_{le} = \sigma\Big(\phi_\mathrm{MLP}\big(\alpha\,\phi_\mathrm{local}(X) + \beta\,\phi_\mathrm{global}(X)\big)\Big),
        \qquad E_{le} = \mathbb{1}[\hat E_{le} > \gamma]

    per candidate pair (j -> i) of a scene, binarised with a straight-through estimator.
    :math:`\phi_\mathrm{local}` sees the two agents' embeddings and their relative position at t0 (the
    connection cue); :math:`\phi_\mathrm{global}` sees the two embeddings, the scene's mean embedding, how
    much closer the other agents are to j than to i, :math:`\frac{1}{N}\sum_w \max(0, d(w, i) - d(w, j))`
    (the isolation j would remove for i, the cue of the cost's global term), and j's distance rank among
    i's neighbours (:func:`pair_context`). ``alpha``, ``beta``, ``gamma``
    are scalars or per scene (from the Flow Regime Encoder). Positions should be in the units the target
    graph was built in (for E_op: divided by the scene's characteristic length).

    Each encoder is a two-layer MLP over the concatenated pair features. Its first layer is linear, so it is
    computed as the sum of its parts: the agent terms (and the scene term) once per agent, gathered per
    pair, plus the small pair-geometry terms; the same function as a first layer over the concatenation,
    without building ``[P, 2 * in_channels + ...]`` inputs for the ``P ~ N^2`` candidate pairs.

    Args:
        in_channels: size of the agent embeddings.
        hidden_channels: width of the encoders.
        radius: candidates within this distance (m); ``None``: all pairs of a scene.

    Shapes:
        - input: embeddings ``[N, in_channels]``, ``pos [N, 2]``, ``batch [N]`` (optional)
        - output: :class:`LearnedGraph`
    """

    def __init__(self, in_channels: int, hidden_channels: int = 64, radius: float | None = None):
        super().__init__()
        self.radius, self.hidden = radius, hidden_channels
        # First layers, by input: the target agent i and the source j (local | global halves), the scene
        # mean (global), the pair geometry (local: rel, d, d^3; global: pair_context).
        self.target = nn.Linear(in_channels, 2 * hidden_channels)
        self.source = nn.Linear(in_channels, 2 * hidden_channels, bias=False)
        self.scene = nn.Linear(in_channels, hidden_channels, bias=False)
        self.local_pair = nn.Linear(4, hidden_channels, bias=False)
        self.global_pair = nn.Linear(2, hidden_channels, bias=False)
        self.local_out = nn.Linear(hidden_channels, hidden_channels)
        self.global_out = nn.Linear(hidden_channels, hidden_channels)
        self.head = MLP([hidden_channels, hidden_channels, 1], norm=None)
        self.reset_parameters()

    def reset_parameters(self):
        # The parts of each first layer drawn as nn.Linear draws the concatenated layer: U(+-1/sqrt(fan_in)).
        h, d = self.hidden, self.target.in_features
        local, global_ = (2 * d + 4) ** -0.5, (3 * d + 2) ** -0.5
        with torch.no_grad():
            for part, bound in ((self.target.weight[:h], local), (self.target.bias[:h], local),
                                (self.source.weight[:h], local), (self.local_pair.weight, local),
                                (self.target.weight[h:], global_), (self.target.bias[h:], global_),
                                (self.source.weight[h:], global_), (self.scene.weight, global_),
                                (self.global_pair.weight, global_)):
                part.uniform_(-bound, bound)
        for module in (self.local_out, self.global_out, self.head):
            module.reset_parameters()

    def candidates(self, pos: Tensor, batch: Tensor | None) -> Tensor:
        return complete_edges(pos, batch) if self.radius is None else radius_edges(pos, batch, self.radius)

    def forward(self, h: Tensor, pos: Tensor, batch: Tensor | None = None, alpha=0.5, beta=0.5,
                gamma=0.5) -> LearnedGraph:
        batch = torch.zeros(h.size(0), dtype=torch.long, device=h.device) if batch is None else batch
        cand = self.candidates(pos, batch)
        j, i = cand
        rel = pos[j] - pos[i]
        d = rel.norm(dim=-1, keepdim=True)
        # index_select, not [i]: its backward is an index_add, measured 11x faster than indexing's here
        scene = self.scene(scatter(h, batch, 0, reduce="mean")).index_select(0, batch)
        target = self.target(h) + F.pad(scene, (self.hidden, 0))
        first = target.index_select(0, i) + self.source(h).index_select(0, j) + torch.cat(
            (self.local_pair(torch.cat((rel, d, d ** 3), -1)), self.global_pair(pair_context(pos, batch, cand))), -1)
        local, global_ = F.relu(first).split(self.hidden, -1)
        local, global_ = self.local_out(local), self.global_out(global_)
        a, b = _per_edge(alpha, batch, i, h), _per_edge(beta, batch, i, h)
        prob = torch.sigmoid(self.head(a[:, None] * local + b[:, None] * global_).squeeze(-1))
        hard = (prob > _per_edge(gamma, batch, i, h)).to(prob.dtype)
        straight_through = hard + prob - prob.detach()
        keep = hard > 0
        return LearnedGraph(cand[:, keep], straight_through[keep], cand, prob)


def pair_context(pos: Tensor, batch: Tensor, pairs: Tensor) -> Tensor:
    """Scene context of each pair (j -> i), ``[P, 2]``: the mean over the scene's agents w of
    ``max(0, d(w, i) - d(w, j))`` (how much closer the others are to j than to i), and the rank of j among
    i's neighbours by distance (0: nearest)."""
    dense, valid = to_dense_batch(pos, batch)
    dist = torch.cdist(dense, dense, compute_mode="donot_use_mm_for_euclid_dist")  # [B, N, N], dist[b, w, v]
    n = dist.size(-1)
    local = torch.cumsum(torch.bincount(batch, minlength=dist.size(0)), 0) - torch.bincount(batch, minlength=dist.size(0))
    slot = torch.arange(batch.numel(), device=pos.device) - local[batch]
    columns = dist.transpose(1, 2).reshape(-1, n)  # row (b, v): distances from every w to v
    j, i = pairs
    to_i, to_j = columns[batch[i] * n + slot[i]], columns[batch[j] * n + slot[j]]
    mask = valid[batch[i]]
    gain = (to_i - to_j).clamp(min=0) * mask
    d_ij = to_i.gather(1, slot[j, None])
    rank = ((to_i < d_ij) & mask).sum(-1) - 1  # i itself (distance 0) is closer than anyone
    return torch.stack((gain.sum(-1) / mask.sum(-1), rank.to(pos.dtype)), -1)


def interaction_loss(prob: Tensor, candidates: Tensor, target: Tensor, num_nodes: int) -> Tensor:
    """L_c: binary cross-entropy of the candidate probabilities against the optimized edges E_op
    (``target`` edge_index; self-loops there are ignored, candidates never include them). Zero (with a
    gradient path) when there is no candidate, e.g. a batch of single-agent scenes."""
    if prob.numel() == 0:
        return prob.sum()
    key = candidates[0] * num_nodes + candidates[1]
    target_key = target[0] * num_nodes + target[1]
    label = torch.isin(key, target_key).to(prob.dtype)
    return F.binary_cross_entropy(prob.clamp(1e-6, 1 - 1e-6), label)


def edge_f1(predicted: Tensor, target: Tensor, num_nodes: int) -> float:
    """F1 score of a predicted edge set against a target edge set (self-loops ignored)."""
    pred = predicted[:, predicted[0] != predicted[1]]
    true = target[:, target[0] != target[1]]
    p, t = pred[0] * num_nodes + pred[1], true[0] * num_nodes + true[1]
    hits = torch.isin(p, t).sum().item()
    if hits == 0:
        return 0.0
    precision, recall = hits / p.numel(), hits / t.numel()
    return 2 * precision * recall / (precision + recall)
