"""The three directed interaction layers of SWIFT on an ordinary PyG graph, next to PyG's own GCNConv.

    python examples/interaction_layers.py

DirectInteractionConv propagates along the edges (M_p), CoInfluencedConv between nodes that share a
source (M_i = A diag(1/colsum) A^T) and CoInfluencingConv between nodes that share a target
(M_t = A^T diag(1/rowsum) A); MultiRelationalConv fuses the three, as the paper's interaction reasoning.
"""

import torch
from torch_geometric.datasets import FakeDataset
from torch_geometric.nn import GCNConv

from swift_pyg.nn import CoInfluencedConv, CoInfluencingConv, DirectInteractionConv, MultiRelationalConv

torch.manual_seed(0)
graph = FakeDataset(num_graphs=1, avg_num_nodes=40, num_channels=16, is_undirected=False)[0]
print(f"a directed graph: {graph.num_nodes} nodes, {graph.num_edges} edges, {graph.num_features} features")
weight = torch.rand(graph.num_edges, requires_grad=True)  # e.g. learned edge probabilities in [0, 1]
for layer in (GCNConv(16, 32), DirectInteractionConv(16, 32), CoInfluencedConv(16, 32), CoInfluencingConv(16, 32)):
    out = layer(graph.x, graph.edge_index, weight)
    print(f"{type(layer).__name__:>22}: {tuple(out.shape)}, mean |h| {out.abs().mean():.3f}")
fused, channels = MultiRelationalConv(16, 32, fusion="attention")(graph.x, graph.edge_index, weight)
fused.sum().backward()
print(
    f"{'MultiRelationalConv':>22}: {tuple(fused.shape)} from channels {tuple(channels.shape)}; "
    f"gradient reaches the edge weights: {bool(weight.grad.abs().sum() > 0)}"
)
