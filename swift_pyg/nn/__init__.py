"""Layers a user imports: interaction convolutions and reasoning, graph learner, flow regime encoder,
attention with positional encoding, (bidirectional) Mamba."""
from .attention import AttentionBlock, positional_encoding
from .conv import CoInfluencedConv, CoInfluencingConv, DirectInteractionConv
from .flow_regime import FlowRegimeEncoder
from .graph_learner import AdaptiveGraphLearner, LearnedGraph, edge_f1, interaction_loss
from .interaction import InteractionReasoning, MultiRelationalConv
from .mamba import BiMamba, Mamba, selective_scan, torch_selective_scan
from .map_encoder import MapEncoder

__all__ = ["AdaptiveGraphLearner", "AttentionBlock", "BiMamba", "Mamba", "CoInfluencedConv", "CoInfluencingConv", "DirectInteractionConv",
           "FlowRegimeEncoder", "InteractionReasoning", "LearnedGraph", "MapEncoder", "MultiRelationalConv", "edge_f1",
           "interaction_loss", "positional_encoding", "selective_scan", "torch_selective_scan"]
