"""Layers a user imports: interaction convolutions and reasoning, graph learner, flow regime encoder,
attention with positional encoding, (bidirectional) Mamba, and the static / dynamic encoders and hybrid
decoder of the paper's trajectory generation."""

from .attention import AttentionBlock, positional_encoding
from .conv import CoInfluencedConv, CoInfluencingConv, DirectInteractionConv
from .flow_regime import FlowRegimeEncoder
from .graph_learner import AdaptiveGraphLearner, LearnedGraph
from .interaction import InteractionReasoning, MultiRelationalConv
from .mamba import BiMamba, Mamba, selective_scan, torch_selective_scan
from .map_encoder import MapEncoder
from .trajectory_stages import DynamicEncoder, HybridDecoder, StaticEncoder

__all__ = [
    "AdaptiveGraphLearner",
    "AttentionBlock",
    "BiMamba",
    "CoInfluencedConv",
    "CoInfluencingConv",
    "DirectInteractionConv",
    "DynamicEncoder",
    "FlowRegimeEncoder",
    "HybridDecoder",
    "InteractionReasoning",
    "LearnedGraph",
    "Mamba",
    "MapEncoder",
    "MultiRelationalConv",
    "StaticEncoder",
    "positional_encoding",
    "selective_scan",
    "torch_selective_scan",
]
