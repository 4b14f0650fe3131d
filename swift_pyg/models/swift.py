"""SWIFT assembled from :mod:`swift_pyg.nn` (paper, Overall Framework and Trajectory Generation)."""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

import torch
from torch import Tensor, nn
from torch_geometric.nn import MLP
from torch_geometric.utils import add_self_loops

from ..checks import check_scene_inputs
from ..dense import dense_batch
from ..edges import RADIUS_M, radius_edges
from ..flow import classify_regime, data_statistics
from ..losses import interaction_loss, regime_loss, total_loss, trajectory_loss
from ..nn import (
    AdaptiveGraphLearner,
    BiMamba,
    DynamicEncoder,
    FlowRegimeEncoder,
    HybridDecoder,
    InteractionReasoning,
    MapEncoder,
    StaticEncoder,
)
from ..nn.graph_learner import STRAIGHT_THROUGH
from ..nn.interaction import FUSIONS
from ..nn.trajectory_stages import DECODER_FUSIONS
from ..protocol import PROTOCOLS, get_protocol
from ..smallworld import SmallWorldSpec, small_world_edges
from .prediction import Prediction, decoded, extrapolate, history_features, offsets_and_scales

GRAPHS = ("learned", "radius")
INTERACTION_LOSS_ON = ("probability", "e_le")
#: The paper's SWIFT* (``SWIFTConfig(ablations=SWIFTAblations(**PAPER_VARIANTS[name]))``): in its global-interaction
#: case study without SWIN and the Flow Regime Encoder; in its regime case study (Fig. case2) without the Flow Regime
#: Encoder only, "a static interaction graph that does not respond to macroscopic traffic states".
PAPER_VARIANTS = {
    "swift_star_global": {"graph": "radius", "flow_regime_encoder": False},
    "swift_star_regime": {"flow_regime_encoder": False},
}


def _check_choices(group, choices: dict) -> None:
    for field, allowed in choices.items():
        if getattr(group, field) not in allowed:
            raise ValueError(f"{type(group).__name__}.{field} must be one of {allowed}, got {getattr(group, field)!r}")


@dataclass(frozen=True)
class SWIFTArchitecture:
    r"""SWIFT's sizes and the design choices of its modules.

    Args:
        features: history features per step (x, y, vx, vy, ...); horizon: future steps T; modes: K.
        hidden: model width; heads: attention heads; interaction_layers: L.
        attention_ffn: the feed-forward block of every attention module phi_A, as a multiple of ``hidden``
            (0: none, attention with residual and layer norm only, as the paper writes phi_A; 4: a
            Transformer layer). The default 0 is the cheaper one.
        fusion: ``concat`` / ``add`` / ``attention``: how interaction reasoning merges its three channels,
            f_Theta(H_p, H_i, H_t) (the paper leaves f_Theta open).
        decoder_fusion: how the hybrid decoder fuses the static and dynamic queries, the paper's fusion
            ablation: ``attention`` (Eq. hybrid1, :math:`Q_h = \phi_A(Q_d, Q_s, Q_s)`), ``concat``
            (:math:`Q_h = W [Q_d; q_s]`) or ``add`` (:math:`Q_h = Q_d + q_s`), with :math:`q_s` the static
            query at t0 (Q_s is a sequence over the history, Q_d one query per mode).
        candidates: the learned graph's candidate pairs: each agent's this many nearest agents of its scene
            (``None``: all pairs). E_op links near agents (the connection cost grows as distance^varphi), so
            few of its edges lie beyond; large scenes then cost N k pairs, not N².
        straight_through: the learned graph's straight-through estimator (:data:`~swift_pyg.nn.graph_learner.
            STRAIGHT_THROUGH`): ``kept`` (the default: messages along E_le alone, so the gradient reaches its kept
            edges only) or ``every`` (the paper's: every candidate passes its message weighted 0 or 1, and dropped
            candidates get the gradient too). ``kept`` stays the default because ``every`` measured no better
            (``benchmarks/records/estimator/``: the trajectory loss then drives gamma towards 0 and E_le to twice
            E_op's density, at equal or worse RMSE).
        mamba_state, mamba_expand: state size and inner expansion of the BiMamba blocks.
        use_map: encode lanes (``lane_pos``) with :class:`MapEncoder` as the road features; False is the
            paper's map-free setting (NGSIM, MoCAD), where F_i takes their place.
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
    candidates: int | None = 16
    straight_through: str = "kept"
    mamba_state: int = 8
    mamba_expand: int = 1
    use_map: bool = False

    def __post_init__(self):
        for name in ("features", "horizon", "modes", "hidden", "heads", "interaction_layers", "mamba_state",
                     "mamba_expand", "candidates"):  # fmt: skip
            value = getattr(self, name)
            if not (value is None and name == "candidates") and not (isinstance(value, int) and value >= 1):
                raise ValueError(f"SWIFTArchitecture.{name} must be a whole number >= 1, got {value!r}")
        _check_choices(self, {"fusion": FUSIONS, "decoder_fusion": DECODER_FUSIONS,
                              "straight_through": STRAIGHT_THROUGH})  # fmt: skip
        if self.attention_ffn < 0:
            raise ValueError(f"SWIFTArchitecture.attention_ffn must be >= 0, got {self.attention_ffn}")


@dataclass(frozen=True)
class SWIFTAblations:
    r"""The switches of the paper's ablation tables; modules an ablation removes are not built, so every
    parameter of a configuration is trained.

    Args:
        pairwise: direct interactions only ("without IR").
        static_encoder, dynamic_encoder, hybrid_decoder: False removes that stage ("without SE / DE /
            hybrid decoder"; without the hybrid decoder the output MLP reads the dynamic queries directly,
            and the static encoder, which only feeds the hybrid decoder, is not built either).
        flow_regime_encoder: False uses fixed weights ("without FRE"): the graph spec's alpha, beta and
            ``gamma``.
        gamma: the learned graph's threshold without the Flow Regime Encoder.
        graph: ``learned`` (SWIN: the adaptive graph learner) or ``radius`` (a radius graph of ``radius``
            metres: without SWIN). The paper's two SWIFT* variants are :data:`PAPER_VARIANTS`.
        self_loops: every agent's :math:`e_{ii} = 1` in the interaction graph (E_le or the radius graph), the
            paper's edge rule; it enters all three adjacencies (see :mod:`swift_pyg.nn.conv`).
    """

    pairwise: bool = False
    static_encoder: bool = True
    dynamic_encoder: bool = True
    hybrid_decoder: bool = True
    flow_regime_encoder: bool = True
    gamma: float = 0.5
    graph: str = "learned"
    radius: float = RADIUS_M
    self_loops: bool = True

    def __post_init__(self):
        _check_choices(self, {"graph": GRAPHS})


@dataclass(frozen=True)
class SWIFTLoss:
    r"""What SWIFT's loss :math:`\lambda_a L_a + \lambda_b L_b + \lambda_c L_c` compares and weighs.

    Args:
        protocol: the name of a :class:`~swift_pyg.protocol.Protocol`, which selects the trajectory loss
            (``highway``: L_MSE + L_NLL, ``nuscenes``: L_ADE + L_NLL).
        loss_weights: (lambda_a, lambda_b, lambda_c); None: the protocol's.
        e_op: the learner's target E_op: ``precomputed`` (``data.edge_index``, from the ``SmallWorldGraph``
            transform) or ``online`` (the batched annealer with the encoder's current alpha, beta, detached,
            and the rest of the model's :class:`~swift_pyg.smallworld.SmallWorldSpec`, e.g. the varphi of
            the paper's varphi ablation). The paper optimises E_op per scene before training
            ("the optimization algorithm constructs an optimal interaction graph, which serves as the
            ground truth"), so ``precomputed`` is the default; it also keeps the annealer out of the loop.
        interaction_loss_on: what L_c compares with E_op: ``e_le`` (default), the thresholded E_le through its
            straight-through surrogate :math:`\sigma((\hat E_{le} - \gamma) / \tau)`, as the paper's L_c
            (Training Details) writes it, so that L_c reaches gamma too; or ``probability``, the learner's
            :math:`\hat E_{le}` before the threshold, where gamma learns from the trajectory loss alone.
    """

    protocol: str = "highway"
    loss_weights: tuple | None = None
    e_op: str = "precomputed"
    interaction_loss_on: str = "e_le"

    def __post_init__(self):
        _check_choices(self, {"protocol": tuple(PROTOCOLS), "e_op": ("precomputed", "online"),
                              "interaction_loss_on": INTERACTION_LOSS_ON})  # fmt: skip
        weights = get_protocol(self.protocol).loss_weights if self.loss_weights is None else self.loss_weights
        if len(weights) != 3:
            raise ValueError(f"SWIFTLoss.loss_weights must be (lambda_a, lambda_b, lambda_c), got {weights!r}")
        object.__setattr__(self, "loss_weights", tuple(float(w) for w in weights))


#: The groups of :class:`SWIFTConfig`: its field names and their classes (``model.config.<group>.<field>``).
SWIFT_GROUPS = {"architecture": SWIFTArchitecture, "ablations": SWIFTAblations, "loss": SWIFTLoss}


@dataclass(frozen=True)
class SWIFTConfig:
    """SWIFT's configuration in three groups: :class:`SWIFTArchitecture` (sizes and module choices),
    :class:`SWIFTAblations` (the paper's ablation switches) and :class:`SWIFTLoss` (what the loss compares and
    weighs). A run configuration's ``model.config`` holds the same groups as mappings
    (``model.config.ablations.pairwise=true``)."""

    architecture: SWIFTArchitecture = SWIFTArchitecture()
    ablations: SWIFTAblations = SWIFTAblations()
    loss: SWIFTLoss = SWIFTLoss()

    @classmethod
    def from_dict(cls, config: dict) -> SWIFTConfig:
        """A configuration from a mapping of groups to mappings of their fields (missing ones: the defaults)."""
        unknown = sorted(set(config) - set(SWIFT_GROUPS))
        if unknown:
            raise ValueError(f"SWIFTConfig has the groups {list(SWIFT_GROUPS)}, not {unknown}")
        return cls(**{name: group(**(config.get(name) or {})) for name, group in SWIFT_GROUPS.items()})

    def replace(self, **groups: dict) -> SWIFTConfig:
        """This configuration with fields of its groups changed: ``config.replace(ablations={"graph": "radius"})``."""
        return SWIFTConfig(**{name: dataclasses.replace(getattr(self, name), **groups.get(name, {}))
                              for name in SWIFT_GROUPS})  # fmt: skip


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

    Args:
        config: :class:`SWIFTConfig`.
        graph: the :class:`~swift_pyg.smallworld.SmallWorldSpec` of E_op: the learned graph sees positions in
            its length scale, the online E_op is annealed with it, and without the Flow Regime Encoder its
            alpha, beta are the fixed weights. Give the spec the dataset's ``SmallWorldGraph`` used.
    """

    def __init__(self, config: SWIFTConfig = SWIFTConfig(), graph: SmallWorldSpec = SmallWorldSpec()):
        super().__init__()
        self.config = config
        self.graph = graph
        a, off = config.architecture, config.ablations
        d = a.hidden
        self.embed = MLP([a.features + 1, d, d], norm=None)
        mamba = dict(d_state=a.mamba_state, expand=a.mamba_expand)
        # Without the hybrid decoder only t0 of the history is read, where a backward scan has seen t0 alone.
        self.history = BiMamba(d, **mamba, directions=2 if off.hybrid_decoder else 1)
        # With a radius graph alpha, beta, gamma steer nothing: only the regime logits remain.
        self.regime_encoder = (
            FlowRegimeEncoder(hidden=d, with_params=off.graph == "learned") if off.flow_regime_encoder else None
        )
        self.learner = (
            AdaptiveGraphLearner(
                d, d, max_candidates=a.candidates, self_loops=off.self_loops, straight_through=a.straight_through
            )
            if off.graph == "learned"
            else None
        )
        self.interaction = InteractionReasoning(d, d, d, a.interaction_layers, a.fusion, off.pairwise)
        # The static queries reach the output only through the hybrid decoder.
        static = off.static_encoder and off.hybrid_decoder
        self.map_encoder = MapEncoder(d) if a.use_map and static else None
        attention = dict(heads=a.heads, ffn=a.attention_ffn)
        self.static_encoder = StaticEncoder(d, **attention, **mamba) if static else None
        self.mode_queries = nn.Parameter(torch.randn(a.modes, d) * 0.1)
        self.dynamic_encoder = DynamicEncoder(d, **attention) if off.dynamic_encoder else None
        self.hybrid_decoder = (
            HybridDecoder(d, a.modes, a.decoder_fusion, **attention, **mamba) if off.hybrid_decoder else None
        )
        self.head = MLP([d, 2 * d, a.horizon * 4], norm=None)
        self.mode_logit = MLP([d, d, 1], norm=None)

    def scene_parameters(self, data, batch: Tensor, graph_params: Tensor | None = None) -> tuple[Tensor, Tensor | None]:
        """``(alpha, beta, gamma) [B, 3]`` and regime logits ``[B, 3]`` of each scene (the fixed values and
        no logits without the Flow Regime Encoder). ``graph_params`` (``[3]`` or ``[B, 3]``) replaces the
        encoder's values, its logits kept: the alpha / beta / gamma grid of ``tab:flowadapt``."""
        scenes = int(batch.max()) + 1
        fixed = torch.tensor([self.graph.alpha, self.graph.beta, self.config.ablations.gamma], device=data.x.device)
        given = None if graph_params is None else graph_params.to(fixed).expand(scenes, 3)
        if self.regime_encoder is None:
            return (fixed.expand(scenes, 3) if given is None else given), None
        params, logits, _ = self.regime_encoder(data_statistics(data))
        if given is not None:
            return given, logits
        return (fixed.expand(scenes, 3) if params is None else params), logits

    @staticmethod
    def lane_batch(data) -> Tensor:
        """The scene of each lane: ``lane_pos_batch``, or zeros for one unbatched scene."""
        if "lane_pos_batch" in data:
            return data.lane_pos_batch
        if getattr(data, "batch", None) is None:
            return torch.zeros(data.lane_pos.size(0), dtype=torch.long, device=data.lane_pos.device)
        raise ValueError(
            "SWIFT(use_map=True) needs lane_pos_batch: batch the scenes with follow_batch=swift_pyg.data.FOLLOW_BATCH"
        )

    def forward(self, data, graph_params: Tensor | None = None, agents: Tensor | None = None) -> Prediction:
        """The :class:`Prediction` of every agent of ``data`` (a scene or a batch of them), or with ``agents``
        (bool ``[N]``) of those agents: every agent is encoded and reasons over the graph (each one is a key of its
        scene), the static encoder onwards decode only ``agents`` (per agent, so their modes are those of the
        full pass); training decodes the scored agents. ``graph_params`` (``[3]`` or ``[B, 3]``) fixes (alpha,
        beta, gamma) instead of the Flow Regime Encoder's."""
        check_scene_inputs(data)
        a, off = self.config.architecture, self.config.ablations
        batch = (
            data.batch
            if getattr(data, "batch", None) is not None
            else torch.zeros(data.num_nodes, dtype=torch.long, device=data.x.device)
        )
        x, x_mask = data.x, data.x_mask
        steps = self.embed(history_features(x, x_mask))
        rows = decoded(agents)
        if agents is None:
            sequence = self.history(steps, x_mask)  # [N, H, D]
            v = sequence[:, -1]  # t0 is always observed
        else:  # the decoded agents' sequences, every agent's t0
            sequence, v = self.history(steps, x_mask, rows=agents)
        params, logits = self.scene_parameters(data, batch, graph_params)
        # Interaction graph: learned E_le (positions in the scenes' characteristic length, like E_op).
        if self.learner is not None:
            _, _, length = self.graph.distances(x, x_mask, batch)
            graph = self.learner(v, data.pos / length[batch, None], batch, params[:, 0], params[:, 1], params[:, 2])
            messages, edge_weight, candidates, edge_prob = graph
            edge_index = graph.kept()  # E_le: the messages' edges less the dropped candidates of "every"
        else:
            edge_index = radius_edges(data.pos, batch, off.radius)
            if off.self_loops:
                edge_index = add_self_loops(edge_index, num_nodes=data.num_nodes)[0]
            messages, edge_weight, edge_prob, candidates = edge_index, None, None, None
        f_i = self.interaction(v, messages, edge_weight)  # [N, D]
        scene_f_i, scene_mask = dense_batch(f_i, batch)  # [B, M, D], keys per scene
        q_s, q_mask, q_batch = sequence, x_mask[rows], batch[rows]  # the decoded agents
        if self.static_encoder is not None:
            if self.map_encoder is not None:
                lane_batch = self.lane_batch(data)
                road = self.map_encoder(data.lane_pos, data.lane_mask, lane_batch, data.get("lane_edge_index"))
                keys, key_mask = dense_batch(road, lane_batch, batch_size=scene_f_i.size(0))
            else:
                keys, key_mask = scene_f_i, scene_mask
            q_s = self.static_encoder(q_s, q_mask, keys, key_mask, q_batch)
        q_d = self.mode_queries.unsqueeze(0) + f_i[rows].unsqueeze(1)  # [n, K, D]: K mode queries per agent
        if self.dynamic_encoder is not None:
            q_d = self.dynamic_encoder(q_d, scene_f_i, scene_mask, q_batch)
        modes = q_d if self.hybrid_decoder is None else self.hybrid_decoder(q_d, q_s, q_mask)  # F_m
        out = self.head(modes).view(-1, a.modes, a.horizon, 4)
        prior = extrapolate(data.pos[rows], x[rows, -1, 2:4], data.dt, a.horizon, q_batch)  # constant velocity
        trajectory, scale = offsets_and_scales(out, prior.unsqueeze(1))
        prob = self.mode_logit(modes).squeeze(-1).softmax(-1)
        return Prediction(trajectory, scale, prob, logits, params, edge_index, edge_prob, candidates, agents)

    def gamma_gradients(self, data) -> dict[str, float]:
        r"""How strongly each loss term trains the threshold gamma of the learned graph on ``data``: the norm over
        its scenes of :math:`\partial (\lambda L) / \partial \gamma` for the trajectory, regime and interaction
        terms (empty where gamma is not the Flow Regime Encoder's: a radius graph, or fixed weights)."""
        out = self(data)
        if self.learner is None or out.params is None or not out.params.requires_grad:
            return {}
        terms = self.loss(data, out)
        norms = {}
        for name, weight in zip(("trajectory", "regime", "interaction"), self.config.loss.loss_weights, strict=True):
            term = terms[name] * weight
            reached = term.requires_grad
            grad = torch.autograd.grad(term, out.params, retain_graph=True, allow_unused=True)[0] if reached else None
            norms[name] = 0.0 if grad is None else float(grad[:, 2].norm())
        return norms

    def loss(self, data, out: Prediction) -> dict[str, Tensor]:
        """The paper's L = lambda_a L_a + lambda_b L_b + lambda_c L_c, and its terms.

        L_a over ``data.target_mask``; L_b against ``data.regime`` (or, without it, the labels of
        :func:`swift_pyg.flow.classify_regime`); L_c against E_op (see :attr:`SWIFTLoss.e_op`).
        """
        c = self.config.loss
        t = data.target_mask
        terms = {
            "trajectory": trajectory_loss(
                *out.of(t),
                data.y[t],
                data.y_mask[t],
                c.protocol,
                k=self.config.architecture.modes,
            )
        }
        zero = out.trajectory.new_zeros(())
        if out.regime_logits is not None:
            labels = data.regime if "regime" in data else classify_regime(data_statistics(data))
            terms["regime"] = regime_loss(out.regime_logits, labels)
        else:
            terms["regime"] = zero
        if out.edge_prob is not None:
            if c.e_op == "online":
                target = small_world_edges(
                    data, self.graph, alpha=out.params[:, 0].detach(), beta=out.params[:, 1].detach()
                )
            elif "edge_index" in data:
                target = data.edge_index
            else:
                raise ValueError(
                    "SWIFT.loss: e_op='precomputed' needs data.edge_index (use the SmallWorldGraph "
                    "pre_transform) or set e_op='online'"
                )
            prob = out.edge_prob
            if c.interaction_loss_on == "e_le":
                prob = torch.sigmoid(self.learner.margin(prob, out.params[:, 2], data.get("batch"), out.candidates[1]))
            terms["interaction"] = interaction_loss(prob, out.candidates, target, data.num_nodes)
        else:
            terms["interaction"] = zero
        terms["total"] = total_loss(terms["trajectory"], terms["regime"], terms["interaction"], c.loss_weights)
        return terms
