"""Layers a user imports: interaction convolutions, interaction reasoning, graph learner, flow regime encoder."""
from .conv import CoInfluencedConv, CoInfluencingConv, DirectInteractionConv
from .flow_regime import FlowRegimeEncoder
from .graph_learner import AdaptiveGraphLearner, LearnedGraph, edge_f1, interaction_loss
from .interaction import InteractionReasoning, MultiRelationalConv

__all__ = ["AdaptiveGraphLearner", "CoInfluencedConv", "CoInfluencingConv", "DirectInteractionConv",
           "FlowRegimeEncoder", "InteractionReasoning", "LearnedGraph", "MultiRelationalConv", "edge_f1",
           "interaction_loss"]
