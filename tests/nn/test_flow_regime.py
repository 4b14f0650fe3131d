import pytest
import torch

from swift_pyg.losses import regime_loss
from swift_pyg.nn import FlowRegimeEncoder


def test_shapes_range_and_weights():
    encoder = FlowRegimeEncoder(hidden=16)
    stats = torch.rand(7, 8) * torch.tensor([30, 5, 100, 100, 5, 2, 20, 5])
    params, logits, weights = encoder(stats)
    assert params.shape == logits.shape == weights.shape == (7, 3)
    assert ((params > 0) & (params < 1)).all()
    assert torch.allclose(weights.sum(-1), torch.ones(7))


def test_gradients_reach_every_parameter():
    torch.manual_seed(0)
    encoder = FlowRegimeEncoder(hidden=8)
    params, logits, _ = encoder(torch.rand(5, 8) * 20)
    loss = params.sum() + regime_loss(logits, torch.tensor([0, 1, 2, 1, -1]))
    loss.backward()
    for name, p in encoder.named_parameters():  # a gradient that is zero everywhere trains nothing
        assert p.grad is not None and torch.isfinite(p.grad).all() and p.grad.abs().sum() > 0, name


def test_regime_loss_ignores_unlabelled_scenes():
    logits = torch.tensor([[5.0, 0.0, 0.0], [0.0, 0.0, 0.0]])
    assert regime_loss(logits, torch.tensor([0, -1])) == pytest.approx(
        torch.nn.functional.cross_entropy(logits[:1], torch.tensor([0])).item()
    )


def test_reset_and_bad_scales():
    encoder = FlowRegimeEncoder(hidden=8)
    before = encoder.decoder.lins[0].weight.clone()
    encoder.reset_parameters()
    assert not torch.equal(before, encoder.decoder.lins[0].weight)
    with pytest.raises(ValueError, match="feature_scales"):
        FlowRegimeEncoder(in_features=3)
