import math

import pytest
import torch

from swift_pyg.losses import ade_loss, laplace_nll, mse_loss, regime_loss, total_loss, trajectory_loss
from swift_pyg.protocol import NUSCENES


def two_modes():
    y = torch.zeros(1, 2, 2)
    y_mask = torch.ones(1, 2, dtype=torch.bool)
    pred = torch.zeros(1, 2, 2, 2)
    pred[0, 0, :, 0] = 1.0  # mode 0: 1 m off at both steps
    pred[0, 1, :, 0] = 3.0  # mode 1: 3 m off
    scale = torch.ones(1, 2, 2, 2)
    prob = torch.tensor([[0.25, 0.75]])
    return pred, scale, prob, y, y_mask


def test_laplace_nll_by_hand():
    pred, scale, prob, y, y_mask = two_modes()
    # best mode 0: per step log(2)*2 (x and y) + |1|/1 -> 2 log 2 + 1; soft target softmax(-[1, 3])
    target = torch.softmax(torch.tensor([-1.0, -3.0]), 0)
    expected = 2 * math.log(2) + 1 - 0.5 * float((target * torch.log(prob[0])).sum())
    assert laplace_nll(pred, scale, prob, y, y_mask).item() == pytest.approx(expected, rel=1e-6)


def test_ade_and_mse_by_hand_and_masks():
    pred, scale, prob, y, y_mask = two_modes()
    assert ade_loss(pred, prob, y, y_mask).item() == pytest.approx(1.0)
    assert ade_loss(pred, prob, y, y_mask, k=1).item() == pytest.approx(3.0)  # only the most probable mode
    assert mse_loss(pred, prob, y, y_mask).item() == pytest.approx(9.0)
    # A masked step changes nothing; an agent without a future is left out.
    pred2 = pred.clone()
    pred2[0, :, 1] = 100.0
    masked = torch.tensor([[True, False]])
    assert mse_loss(pred2, prob, y, masked).item() == pytest.approx(9.0)
    extra = lambda t: torch.cat((t, t * 0 + 5), 0)  # noqa: E731
    none = torch.cat((y_mask, torch.zeros_like(y_mask)), 0)
    assert mse_loss(extra(pred), extra(prob), extra(y), none).item() == pytest.approx(9.0)
    assert laplace_nll(extra(pred), extra(scale), extra(prob), extra(y), none).item() == pytest.approx(
        laplace_nll(pred, scale, prob, y, y_mask).item()
    )


def test_protocols_and_total():
    pred, scale, prob, y, y_mask = two_modes()
    nll = laplace_nll(pred, scale, prob, y, y_mask)
    assert trajectory_loss(pred, scale, prob, y, y_mask, "highway") == pytest.approx((nll + 9.0).item())
    assert trajectory_loss(pred, scale, prob, y, y_mask, NUSCENES) == pytest.approx((nll + 1.0).item())
    la, lb, lc = NUSCENES.loss_weights
    assert total_loss(torch.tensor(2.0), torch.tensor(1.0), torch.tensor(4.0), (la, lb, lc)) == pytest.approx(
        2.0 + 0.3 + 1.2
    )
    assert regime_loss(torch.zeros(2, 3), torch.tensor([0, 2])).item() == pytest.approx(math.log(3))


def test_gradients_flow_to_predictions_scales_and_probabilities():
    pred, scale, prob, y, y_mask = two_modes()
    pred.requires_grad_(True)
    scale.requires_grad_(True)
    logits = torch.zeros(1, 2, requires_grad=True)
    trajectory_loss(pred, scale, logits.softmax(-1), y, y_mask, "highway").backward()
    assert pred.grad.abs().sum() > 0 and scale.grad.abs().sum() > 0 and logits.grad.abs().sum() > 0
