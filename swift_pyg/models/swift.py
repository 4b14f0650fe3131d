"""SWIFT assembled from :mod:`swift_pyg.nn` (paper, Overall Framework and Trajectory Generation)."""
from __future__ import annotations

from dataclasses import dataclass
from typing import NamedTuple

import torch
from torch import Tensor, nn
from torch_geometric.nn import MLP

from ..dense import dense_batch
from ..flow import classify_regime, scene_statistics
from ..losses import LOSS_WEIGHTS, regime_loss, total_loss, trajectory_loss
from ..nn import (
    AdaptiveGraphLearner,
    AttentionBlock,
    BiMamba,
    FlowRegimeEncoder,
    InteractionReasoning,
    MapEncoder,
    interaction_loss,
)
from ..nn.interaction import FUSIONS
from ..smallworld.baselines import radius_edges
from ..smallworld.distance import scene_distances
from ..smallworld.graph import small_world_edges
from .prediction import extrapolate, history_features, offsets_and_scales

GRAPHS = ("learned", "radius")
DECODER_FUSIONS = ("attention", "concat", "add")


@dataclass(frozen=True)
class SWIFTConfig:
    """Sizes and the ablation switches of the paper's tables.

    Args:
        features: history features per step (x, y, vx, vy, ...); horizon: future steps T; modes: K.
        hidden: model width; heads: attention heads; interaction_layers: L.
        attention_ffn: the feed-forward block of every attention module phi_A, as a multiple of ``hidden``
            (0: none, attention with residual and layer norm only, as the paper writes phi_A; 4: a
            Transformer layer). The default 0 was never worse in our measurements and is cheaper: on
            simulated traffic, RMSE at 5 s of 3.77 against 5.85 m (4 min of training, 5 simulated minutes)
            and 4.44 against 4.44 m (the demo's settings).
        decoder_fusion: how the hybrid decoder fuses the static and dynamic queries, the paper's fusion
            ablation: ``attention`` (Eq. hybrid1, :math:`Q_h = \phi_A(Q_d, Q_s, Q_s)`), ``concat``
            (:math:`Q_h = W [Q_d; q_s]`) or ``add`` (:math:`Q_h = Q_d + q_s`), with :math:`q_s` the static
            query at t0 (Q_s is a sequence over the history, Q_d one query per mode).
        fusion: ``concat`` / ``add`` / ``attention``: how interaction reasoning merges its three channels,
            f_Theta(H_p, H_i, H_t) (the paper leaves f_Theta open).
        pairwise: direct interactions only ("without IR").
        static_encoder, dynamic_encoder, hybrid_decoder: False removes that stage ("without SE / DE /
            hybrid decoder"; without the hybrid decoder the output MLP reads the dynamic queries directly,
            and the static encoder, which only feeds the hybrid decoder, is not built either).
        flow_regime_encoder: False uses the fixed ``alpha``, ``beta``, ``gamma`` ("without FRE").
        graph: ``learned`` (SWIN: the adaptive graph learner) or ``radius`` (a radius graph of
            ``radius`` metres, the paper's SWIFT* without SWIN).
        mamba_state, mamba_expand: state size and inner expansion of the BiMamba blocks.
        use_map: encode lanes (``lane_pos``) with :class:`MapEncoder` as the road features; False is the
            paper's map-free setting (NGSIM, MoCAD), where F_i takes their place.
        e_op: the learner's target E_op: ``precomputed`` (``data.edge_index``, from the ``SmallWorldGraph``
            transform, with alpha, beta of the scene's regime) or ``online`` (the batched annealer with the
            encoder's current alpha, beta, detached, and the cost exponent ``varphi``, the paper's
            varphi ablation; a precomputed E_op takes it from ``SmallWorldGraph(varphi=...)``). The paper optimises E_op per scene before training
            ("the optimization algorithm constructs an optimal interaction graph, which serves as the
            ground truth"), so ``precomputed`` is the default; it also keeps the annealer out of the loop.
        protocol, loss_weights: the trajectory loss (``ngsim``: L_MSE + L_NLL, ``nuscenes``: L_ADE + L_NLL)
            and (lambda_a, lambda_b, lambda_c).

    Modules an ablation removes are not built, so every parameter of a configuration is trained.
    """

    features: int = 4
    horizon: int = 25
    modes: int = 6
    hidden: int = 64
    heads: int = 4
    attention_ffn: int = 0
    interaction_layers: int = 2
    fusion: str = "concat"
    decoder_fusion: str = "attention"
    pairwise: bool = False
    static_encoder: bool = True
    dynamic_encoder: bool = True
    hybrid_decoder: bool = True
    flow_regime_encoder: bool = True
    alpha: float = 0.45
    beta: float = 0.55
    gamma: float = 0.5
    graph: str = "learned"
    radius: float = 15.0
    mamba_state: int = 8
    mamba_expand: int = 1
    use_map: bool = False
    e_op: str = "precomputed"
    varphi: float = 3.0
    protocol: str = "ngsim"
    loss_weights: tuple = LOSS_WEIGHTS["ngsim"]

    def __post_init__(self):
        for field, choices in (("graph", GRAPHS), ("fusion", FUSIONS), ("decoder_fusion", DECODER_FUSIONS),
                               ("e_op", ("precomputed", "online")), ("protocol", ("ngsim", "nuscenes"))):
            if getattr(self, field) not in choices:
                raise ValueError(f"SWIFTConfig.{field} must be one of {choices}, got {getattr(self, field)!r}")
        if self.attention_ffn < 0:
            raise ValueError(f"SWIFTConfig.attention_ffn must be >= 0, got {self.attention_ffn}")


class SWIFTOutput(NamedTuple):
    """Predictions for every agent (scene frame), and what the losses need."""

    trajectory: Tensor      # [N, K, T, 2] positions
    scale: Tensor           # [N, K, T, 2] Laplace scales
    prob: Tensor            # [N, K] mode probabilities
    regime_logits: Tensor | None  # [B, 3] (None without the Flow Regime Encoder)
    params: Tensor          # [B, 3] alpha, beta, gamma
    edge_index: Tensor      # E_le (or the radius graph)
    edge_prob: Tensor | None
    candidates: Tensor | None


class SWIFT(nn.Module):
    r"""SWIFT: history encoder -> Flow Regime Encoder (alpha, beta, gamma) -> adaptive graph learner (E_le)
    -> interaction reasoning (F_i) -> static encoder -> dynamic encoder -> hybrid decoder -> K modes of
    (x, y, scale_x, scale_y) per future step and mode probabilities, for **every agent** of every scene
    of a PyG batch in one pass.

    * History: per-step embedding of the masked history and a :class:`BiMamba` over time; its last
      step is the agent embedding :math:`V^{(0)}` and the sequence initialises the static query
      :math:`Q_s`.
    * Static encoder: :math:`Q_s = \phi_{BM}(\phi_A(Q_s, F_r + PE(F_r), F_r))` with road features from
      :class:`MapEncoder` when the batch has ``lane_pos`` (with ``lane_pos_batch``), else the scene's
      interaction features :math:`F_i` (the paper's map-free setting). PE goes on the history queries
      only: :math:`F_r` is a set (lanes or agents), and PE over its arbitrary order, as the paper's
      :math:`F_r + PE(F_r)` reads, would make predictions depend on the order of the agents.
    * Dynamic encoder: K learned mode queries plus :math:`F_i`, attention over the scene's :math:`F_i`,
      then self-attention among the modes.
    * Hybrid decoder: :math:`Q_h = \phi_A(Q_d, Q_s, Q_s)`, self-attention, then
      :math:`F_m = \phi_{BM}(Q_h \oplus Q_s \oplus Q_d)`, and an MLP per mode.

    Positions are predicted as accumulated offsets from the agent's constant-velocity extrapolation (position
    and velocity features at t0, scene frame), so that an untrained model starts at the kinematic baseline
    (the paper does not say what its MLP decoder outputs; this is our choice).
    """

    def __init__(self, config: SWIFTConfig = SWIFTConfig()):
        super().__init__()
        self.config = c = config
        d = c.hidden
        self.embed = MLP([c.features + 1, d, d], norm=None)
        mamba = dict(d_state=c.mamba_state, expand=c.mamba_expand)
        self.history = BiMamba(d, **mamba)
        # With a radius graph (SWIFT*) alpha, beta, gamma steer nothing: only the regime logits remain.
        self.regime_encoder = FlowRegimeEncoder(hidden=d, with_params=c.graph == "learned") \
            if c.flow_regime_encoder else None
        self.learner = AdaptiveGraphLearner(d, d) if c.graph == "learned" else None
        self.interaction = InteractionReasoning(d, d, d, c.interaction_layers, c.fusion, c.pairwise)
        # The static queries reach the output only through the hybrid decoder.
        static = c.static_encoder and c.hybrid_decoder
        self.map_encoder = MapEncoder(d) if c.use_map and static else None
        attention = dict(heads=c.heads, ffn=c.attention_ffn)
        if static:
            self.static_attention = AttentionBlock(d, key_positional=False, **attention)
            self.static_mamba = BiMamba(d, **mamba)
        self.mode_queries = nn.Parameter(torch.randn(c.modes, d) * 0.1)
        if c.dynamic_encoder:
            self.dynamic_cross = AttentionBlock(d, query_positional=False, key_positional=False, **attention)
            self.dynamic_self = AttentionBlock(d, **attention)
        if c.hybrid_decoder:
            if c.decoder_fusion == "attention":
                self.hybrid_cross = AttentionBlock(d, **attention)
            elif c.decoder_fusion == "concat":
                self.hybrid_concat = nn.Linear(2 * d, d)
            self.hybrid_self = AttentionBlock(d, **attention)
            self.hybrid_mamba = BiMamba(d, **mamba)
        self.head = MLP([d, 2 * d, c.horizon * 4], norm=None)
        self.mode_logit = MLP([d, d, 1], norm=None)

    def scene_parameters(self, data, batch: Tensor) -> tuple[Tensor, Tensor | None]:
        """``(alpha, beta, gamma) [B, 3]`` and regime logits ``[B, 3]`` of each scene (the fixed values and
        no logits without the Flow Regime Encoder)."""
        if self.regime_encoder is None:
            fixed = torch.tensor([self.config.alpha, self.config.beta, self.config.gamma], device=data.x.device)
            return fixed.expand(int(batch.max()) + 1, 3), None
        params, logits, _ = self.regime_encoder(scene_statistics(data.x, data.x_mask, batch, data.dt))
        if params is None:
            params = torch.tensor([self.config.alpha, self.config.beta, self.config.gamma],
                                  device=data.x.device).expand(logits.size(0), 3)
        return params, logits

    def fuse(self, q_d: Tensor, q_s: Tensor, x_mask: Tensor) -> Tensor:
        """The hybrid query before its self-attention (``SWIFTConfig.decoder_fusion``): ``[N, K, D]``."""
        fusion = self.config.decoder_fusion
        if fusion == "attention":
            return self.hybrid_cross(q_d, q_s, x_mask)
        q_s0 = q_s[:, -1:].expand_as(q_d)                                   # t0 is always observed
        return self.hybrid_concat(torch.cat((q_d, q_s0), -1)) if fusion == "concat" else q_d + q_s0

    def forward(self, data) -> SWIFTOutput:
        c = self.config
        batch = data.batch if getattr(data, "batch", None) is not None else torch.zeros(
            data.num_nodes, dtype=torch.long, device=data.x.device)
        x, x_mask = data.x, data.x_mask
        steps = self.embed(history_features(x, x_mask))
        sequence = self.history(steps, x_mask)                               # [N, H, D]
        v = sequence[:, -1]                                                  # t0 is always observed
        params, logits = self.scene_parameters(data, batch)
        # Interaction graph: learned E_le (positions in the scenes' characteristic length, like E_op).
        if self.learner is not None:
            _, _, length = scene_distances(x, x_mask, batch)
            graph = self.learner(v, data.pos / length[batch, None], batch, params[:, 0], params[:, 1], params[:, 2])
            edge_index, edge_weight, candidates, edge_prob = graph
        else:
            edge_index = radius_edges(data.pos, batch, c.radius)
            edge_weight, edge_prob, candidates = None, None, None
        f_i = self.interaction(v, edge_index, edge_weight)                  # [N, D]
        scene_f_i, scene_mask = dense_batch(f_i, batch)                     # [B, M, D], keys per scene
        # Static encoder.
        q_s = sequence
        if c.static_encoder and c.hybrid_decoder:
            if self.map_encoder is not None:
                road = self.map_encoder(data.lane_pos, data.lane_mask, data.lane_pos_batch,
                                        data.get("lane_edge_index"))
                keys, key_mask = dense_batch(road, data.lane_pos_batch, batch_size=scene_f_i.size(0))
            else:
                keys, key_mask = scene_f_i, scene_mask
            q_s = self.static_mamba(self.static_attention(q_s, keys, key_mask, batch), x_mask)
        # Dynamic encoder: K mode queries per agent.
        q_d = self.mode_queries.unsqueeze(0) + f_i.unsqueeze(1)             # [N, K, D]
        if c.dynamic_encoder:
            q_d = self.dynamic_self(self.dynamic_cross(q_d, scene_f_i, scene_mask, batch))
        # Hybrid decoder.
        if c.hybrid_decoder:
            q_h = self.hybrid_self(self.fuse(q_d, q_s, x_mask))
            joint = torch.cat((q_h, q_s, q_d), 1)
            joint_mask = torch.cat((torch.ones_like(x_mask[:, :1]).expand(-1, c.modes), x_mask,
                                    torch.ones_like(x_mask[:, :1]).expand(-1, c.modes)), 1)
            modes = self.hybrid_mamba(joint, joint_mask, first=c.modes)      # F_m at the mode positions
        else:
            modes = q_d
        out = self.head(modes).view(-1, c.modes, c.horizon, 4)
        prior = extrapolate(data.pos, x[:, -1, 2:4], data.dt, c.horizon, batch)   # constant velocity
        trajectory, scale = offsets_and_scales(out, prior.unsqueeze(1))
        prob = self.mode_logit(modes).squeeze(-1).softmax(-1)
        return SWIFTOutput(trajectory, scale, prob, logits, params, edge_index, edge_prob, candidates)

    def loss(self, data, out: SWIFTOutput) -> dict[str, Tensor]:
        """The paper's L = lambda_a L_a + lambda_b L_b + lambda_c L_c, and its terms.

        L_a over ``data.target_mask``; L_b against ``data.regime`` (or, without it, the labels of
        :func:`swift_pyg.flow.classify_regime`); L_c against E_op (see ``SWIFTConfig.e_op``).
        """
        c = self.config
        t = data.target_mask
        terms = {"trajectory": trajectory_loss(out.trajectory[t], out.scale[t], out.prob[t], data.y[t],
                                               data.y_mask[t], c.protocol, k=c.modes)}
        zero = out.trajectory.new_zeros(())
        if out.regime_logits is not None:
            batch = data.batch if getattr(data, "batch", None) is not None else torch.zeros_like(data.target_mask,
                                                                                              dtype=torch.long)
            labels = data.regime if "regime" in data else classify_regime(
                scene_statistics(data.x, data.x_mask, batch, data.dt))
            terms["regime"] = regime_loss(out.regime_logits, labels)
        else:
            terms["regime"] = zero
        if out.edge_prob is not None:
            if c.e_op == "online":
                target = small_world_edges(data, alpha=out.params[:, 0].detach(), beta=out.params[:, 1].detach(),
                                           varphi=c.varphi, self_loops=False)
            elif "edge_index" in data:
                target = data.edge_index
            else:
                raise ValueError("SWIFT.loss: e_op='precomputed' needs data.edge_index (use the SmallWorldGraph "
                                 "pre_transform) or set e_op='online'")
            terms["interaction"] = interaction_loss(out.edge_prob, out.candidates, target, data.num_nodes)
        else:
            terms["interaction"] = zero
        terms["total"] = total_loss(terms["trajectory"], terms["regime"], terms["interaction"], c.loss_weights)
        return terms
