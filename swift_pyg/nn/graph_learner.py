"""Adaptive graph learning: the learned interaction edges E_le, supervised by the optimized E_op."""

from __future__ import annotations

from typing import NamedTuple

import torch
import torch.nn.functional as F
from torch import Tensor, nn
from torch_geometric.nn import MLP
from torch_geometric.utils import scatter

from .. import kernels
from ..edges import dense_distances, edge_slots
from .fused import FusedPairLayer

#: The learner's straight-through estimators: ``kept``, the edges of E_le only (dropped candidates pass no message
#: and get no gradient from the messages); ``every``, the paper's estimator over every candidate (each passes its
#: message weighted 1 or 0, so that dropped candidates get the gradient too, at the cost of messages along all).
STRAIGHT_THROUGH = ("kept", "every")


class LearnedGraph(NamedTuple):
    r"""Output of :class:`AdaptiveGraphLearner`.

    ``edge_index``/``edge_weight``: the edges messages pass along, with straight-through weights (1 in the forward
    pass for an edge of E_le, 0 for a dropped candidate; in the backward pass the gradient of
    :math:`\sigma((\hat p - \gamma) / \tau)`, which reaches both the probability and gamma): E_le itself
    (estimator ``kept``) or every candidate (``every``), self-loops last; :meth:`kept` gives E_le.
    ``candidates``/``prob``: every candidate pair and its probability.
    """

    edge_index: Tensor
    edge_weight: Tensor
    candidates: Tensor
    prob: Tensor

    def kept(self) -> Tensor:
        """E_le: the edges of ``edge_index`` whose forward weight is 1, ``[2, E]``."""
        return self.edge_index[:, self.edge_weight.detach() > 0]


def _per_edge(value, batch: Tensor, index: Tensor, like: Tensor) -> Tensor:
    """A scalar or per-scene ``[B]`` value for each candidate edge (by its target's scene)."""
    value = torch.as_tensor(value, dtype=like.dtype, device=like.device)
    return value[batch[index]] if value.ndim else value.expand(index.numel())


class AdaptiveGraphLearner(nn.Module):
    r"""The paper's adaptive graph learning:

    .. math::
        \hat E_{le} = \sigma\Big(\phi_\mathrm{MLP}\big(\alpha\,\phi_\mathrm{local}(X)
            + \beta\,\phi_\mathrm{global}(X)\big)\Big),
        \qquad E_{le} = \mathbb{1}[\hat E_{le} > \gamma]

    per candidate pair (j -> i) of a scene (the paper's adaptive graph learning, with gamma from eq.
    fre-encoders), binarised with a straight-through estimator whose backward pass is that of
    :math:`\sigma((\hat E_{le} - \gamma) / \tau)`: the kept edges weigh exactly 1, and the trajectory loss
    reaches the probabilities and the threshold gamma (so the Flow Regime Encoder learns regime-adaptive
    sparsity). With ``straight_through="kept"`` dropped candidates pass no message, so the trajectory loss can
    prune an edge but not add one; with ``"every"`` (the paper's "Straight-Through Estimator" through the
    binarisation) every candidate passes its message weighted 0 or 1, and the dropped ones get the gradient as
    the kept ones do (:data:`STRAIGHT_THROUGH`). With ``self_loops`` E_le also holds every agent's
    :math:`e_{ii} = 1` (the paper's edge rule: each agent is a source of its own information), with weight 1
    and no gradient, so an agent without a learned edge still reads its own features; the candidates, and
    their probabilities, are the pairs i != j.
    :math:`\phi_\mathrm{local}` sees the two agents' embeddings and their relative position at t0 (the
    connection cue); :math:`\phi_\mathrm{global}` sees the two embeddings, the scene's mean embedding, how
    much closer the other agents are to j than to i, :math:`\frac{1}{N}\sum_w \max(0, d(w, i) - d(w, j))`
    (the isolation j would remove for i, the cue of the cost's global term), and j's distance rank among
    i's neighbours (:func:`pair_context`). ``alpha``, ``beta``, ``gamma``
    are scalars or per scene (from the Flow Regime Encoder). Positions should be in the units the target
    graph was built in (for E_op: divided by the scene's characteristic length).

    Each encoder is a two-layer MLP over the concatenated pair features. Its first layer is linear, so it is
    computed as the sum of its parts: the agent terms (and the scene term) once per agent, gathered per
    pair, plus the small pair-geometry terms (:func:`pair_layer`, one fused pass on the CPU); the same
    function as a first layer over the concatenation, without building ``[P, 2 * in_channels + ...]`` inputs
    for the ``P ~ N^2`` candidate pairs. The encoders' second layers and the first layer of
    :math:`\phi_\mathrm{MLP}` have no activation between them, so they run as one composed product.

    Args:
        in_channels: size of the agent embeddings.
        hidden_channels: width of the encoders.
        radius: candidates within this distance (m); ``None``: all pairs of a scene.
        max_candidates: candidates only among each agent's this many nearest agents (``None``: all), so that
            the pairs grow as N k, not N², in large scenes.
        self_loops: add :math:`e_{ii} = 1` to E_le.
        tau: temperature of the threshold's surrogate gradient: the edges whose probability lies within a few
            tau of gamma carry most of it (:math:`\sigma'(m) / \tau` peaks at :math:`1 / (4 \tau)`).
        straight_through: ``kept`` or ``every`` (:data:`STRAIGHT_THROUGH`), the candidates the estimator's
            gradient reaches.

    Shapes:
        - input: embeddings ``[N, in_channels]``, ``pos [N, 2]``, ``batch [N]`` (optional)
        - output: :class:`LearnedGraph`
    """

    def __init__(self, in_channels: int, hidden_channels: int = 64, radius: float | None = None,
                 max_candidates: int | None = None, self_loops: bool = True, tau: float = 0.1,
                 straight_through: str = "kept"):  # fmt: skip
        super().__init__()
        if not tau > 0:
            raise ValueError(f"AdaptiveGraphLearner: tau must be positive, got {tau}")
        if straight_through not in STRAIGHT_THROUGH:
            raise ValueError(f"AdaptiveGraphLearner: straight_through must be one of {STRAIGHT_THROUGH}, "
                             f"got {straight_through!r}")  # fmt: skip
        self.straight_through = straight_through
        if max_candidates is not None and max_candidates < 1:
            raise ValueError(f"AdaptiveGraphLearner: max_candidates must be >= 1 or None, got {max_candidates}")
        self.radius, self.hidden, self.self_loops, self.tau = radius, hidden_channels, self_loops, tau
        self.max_candidates = max_candidates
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
            for part, bound in (
                (self.target.weight[:h], local),
                (self.target.bias[:h], local),
                (self.source.weight[:h], local),
                (self.local_pair.weight, local),
                (self.target.weight[h:], global_),
                (self.target.bias[h:], global_),
                (self.source.weight[h:], global_),
                (self.scene.weight, global_),
                (self.global_pair.weight, global_),
            ):
                part.uniform_(-bound, bound)
        for module in (self.local_out, self.global_out, self.head):
            module.reset_parameters()

    def candidate_pairs(self, dist: Tensor, pairs: Tensor) -> Tensor:
        """``[B, M, M]`` mask of the candidate pairs ``[b, i, j]``: two agents of a scene, within ``radius``, and j
        among the ``max_candidates`` nearest of i."""
        if self.radius is not None:
            pairs = pairs & (dist <= self.radius)
        k = self.max_candidates
        if k is None or k >= dist.size(-1) - 1:
            return pairs
        nearest = dist.masked_fill(~pairs, float("inf")).topk(k, dim=-1, largest=False).indices
        return pairs & torch.zeros_like(pairs).scatter_(-1, nearest, True)

    def margin(self, prob: Tensor, gamma, batch: Tensor | None, target: Tensor) -> Tensor:
        r""":math:`(\hat E_{le} - \gamma) / \tau` of candidates with probabilities ``prob`` and target agents
        ``target``: E_le keeps those above 0, and :math:`\sigma` of it is E_le relaxed, the straight-through
        surrogate of the binarization."""
        batch = torch.zeros_like(target) if batch is None else batch
        return (prob - _per_edge(gamma, batch, target, prob)) / self.tau

    def forward(self, h: Tensor, pos: Tensor, batch: Tensor | None, alpha, beta, gamma) -> LearnedGraph:
        batch = torch.zeros(h.size(0), dtype=torch.long, device=h.device) if batch is None else batch
        # Candidates and their geometry from the scenes' dense positions and distances, computed once.
        dense, dist, valid, pairs = dense_distances(pos, batch)  # [B, M, M]
        cand, (b, ti, sj) = edge_slots(self.candidate_pairs(dist, pairs), valid)
        j, i = cand
        d = dist[b, ti, sj].unsqueeze(-1)
        scene = self.scene(scatter(h, batch, 0, reduce="mean"))
        target = self.target(h) + F.pad(scene, (self.hidden, 0)).index_select(0, batch)
        geometry = torch.cat((dense[b, sj] - dense[b, ti], d, d**3, pair_context(dist, valid, b, ti, sj)), -1)
        scale = torch.stack((_per_edge(alpha, batch, i, h), _per_edge(beta, batch, i, h)), -1)
        pair_weight = torch.block_diag(self.local_pair.weight, self.global_pair.weight)
        # [alpha relu(local first layer), beta relu(global first layer)]: [P, 2 * hidden]
        scaled = pair_layer(target, self.source(h), geometry, pair_weight, i, j, scale)
        # head(alpha local_out(.) + beta global_out(.)): its first layer composed with local_out and global_out
        # (no activation between them), one [P, 2 * hidden] x [2 * hidden, hidden] product instead of three
        # [P, hidden] x [hidden, hidden] ones; the biases enter through alpha and beta.
        w1, b1 = self.head.lins[0].weight, self.head.lins[0].bias
        composed = w1 @ torch.cat((self.local_out.weight, self.global_out.weight), 1)
        bias = torch.stack((w1 @ self.local_out.bias, w1 @ self.global_out.bias), 1)
        hidden = F.relu(torch.addmm(torch.addmm(b1, scale, bias.t()), scaled, composed.t()))
        prob = torch.sigmoid(self.head.lins[1](hidden).squeeze(-1))
        margin = self.margin(prob, gamma, batch, i)
        keep = margin > 0
        if self.straight_through == "every":
            soft = torch.sigmoid(margin)
            edge_index, edge_weight = cand, keep.to(soft.dtype) + soft - soft.detach()
        else:
            soft = torch.sigmoid(margin[keep])
            edge_index, edge_weight = cand[:, keep], 1.0 + soft - soft.detach()
        if self.self_loops:
            loops = torch.arange(h.size(0), device=h.device)
            edge_index = torch.cat((edge_index, torch.stack((loops, loops))), 1)
            edge_weight = torch.cat((edge_weight, edge_weight.new_ones(h.size(0))))
        return LearnedGraph(edge_index, edge_weight, cand, prob)


def pair_layer(
    target: Tensor, source: Tensor, geometry: Tensor, weight: Tensor, i: Tensor, j: Tensor, scale: Tensor
) -> Tensor:
    r"""The first layer of the pair MLPs and its ReLU, each of the ``K`` groups of channels scaled per pair:

    .. math:: \mathrm{out}_p = \mathrm{ReLU}(T_{i_p} + S_{j_p} + W g_p) \odot [s_{p,1}, \dots, s_{p,K}]

    (each :math:`s_{p,k}` repeated over its ``C / K`` channels); the fused CPU kernel where available
    (:class:`~swift_pyg.nn.fused.FusedPairLayer`), else PyTorch operations.

    Shapes: ``target, source [N, C]``, ``geometry [P, F]``, ``weight [C, F]``, ``i, j [P]``,
    ``scale [P, K]``; returns ``[P, C]``."""
    if kernels.available(target, reduced_precision=True):
        return FusedPairLayer.apply(target, source, geometry, weight, i, j, scale)
    return torch_pair_layer(target, source, geometry, weight, i, j, scale)


def torch_pair_layer(
    target: Tensor, source: Tensor, geometry: Tensor, weight: Tensor, i: Tensor, j: Tensor, scale: Tensor
) -> Tensor:
    """:func:`pair_layer` in PyTorch operations (any device)."""
    # index_select, not [i]: its backward is an index_add, much faster than indexing's on the CPU
    pre = target.index_select(0, i) + source.index_select(0, j) + geometry @ weight.t()
    groups = scale.size(1)  # sizes spelt out: with no pairs (single-agent scenes) -1 would be ambiguous
    return (F.relu(pre).view(pre.size(0), groups, pre.size(1) // groups) * scale.unsqueeze(-1)).view_as(pre)


def pair_context(dist: Tensor, valid: Tensor, b: Tensor, i: Tensor, j: Tensor) -> Tensor:
    """Scene context ``[P, 2]`` of the pairs (j -> i) at dense slots ``(b, i, j)``, from the distances
    ``dist [B, M, M]`` of the padded scenes (``valid [B, M]``): the mean over the scene's agents w of
    ``max(0, d(w, i) - d(w, j))`` (how much closer the others are to j than to i), and the rank of j among
    i's neighbours by distance (0: nearest); ``[P, M]`` work, never ``[B, M, M, M]``."""
    keep = valid[b]  # [P, M] the scene's agents w
    to_i, to_j = dist[b, i], dist[b, j]  # [P, M] d(i, w), d(j, w) (symmetric)
    gain = ((to_i - to_j).clamp_(min=0) * keep).sum(-1) / keep.sum(-1).clamp(min=1)
    # how many valid w are closer to i than j is, less i itself (distance 0)
    rank = ((to_i < dist[b, i, j].unsqueeze(-1)) & keep).sum(-1) - 1
    return torch.stack((gain, rank.to(dist.dtype)), -1)
