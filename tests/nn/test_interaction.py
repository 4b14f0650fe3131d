import pytest
import torch

from swift_pyg.nn import InteractionReasoning, MultiRelationalConv

from .conv.test_interaction_conv import random_graph


@pytest.mark.parametrize("fusion", ["concat", "add", "attention"])
def test_multi_relational_fusions(fusion):
    _, edge_index, weight = random_graph(seed=1)
    layer = MultiRelationalConv(5, 6, fusion=fusion)
    x = torch.randn(9, 5)
    fused, channels = layer(x, edge_index, weight.float())
    assert fused.shape == (9, 6) and channels.shape == (9, 3, 6)
    if fusion == "add":
        assert torch.allclose(fused, channels.sum(1))
    assert fusion in repr(layer)


def test_pairwise_keeps_only_direct_interactions():
    _, edge_index, weight = random_graph(seed=2)
    layer = MultiRelationalConv(5, 6, pairwise=True)
    fused, channels = layer(torch.randn(9, 5), edge_index, weight.float())
    assert channels.shape == (9, 1, 6) and len(layer.convs) == 1
    with pytest.raises(ValueError, match="fusion"):
        MultiRelationalConv(5, 6, fusion="max")


@pytest.mark.parametrize("pairwise", [False, True])
def test_interaction_reasoning_shapes_and_gradients(pairwise):
    _, edge_index, weight = random_graph(seed=3)
    model = InteractionReasoning(5, 16, 8, num_layers=3, pairwise=pairwise, fusion="attention")
    weight = weight.float().requires_grad_(True)
    out = model(torch.randn(9, 5), edge_index, weight)
    assert out.shape == (9, 8)
    out.sum().backward()
    assert weight.grad is not None and torch.isfinite(weight.grad).all()
    assert all(p.grad is not None for p in model.parameters() if p.requires_grad and p.dim() > 1)
    model.reset_parameters()
    with pytest.raises(ValueError, match="num_layers"):
        InteractionReasoning(5, 16, 8, num_layers=0)


def test_shared_adjacencies_equal_layer_by_layer_computation():
    _, edge_index, weight = random_graph(seed=4)
    model = InteractionReasoning(5, 8, 4, num_layers=2)
    x = torch.randn(9, 5)
    h, _ = model.layers[0](x, edge_index, weight.float())
    _, channels = model.layers[1](h.relu(), edge_index, weight.float())
    assert torch.allclose(model(x, edge_index, weight.float()), model.decoder(channels.flatten(1)), atol=1e-6)
