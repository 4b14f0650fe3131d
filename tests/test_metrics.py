import math

import pytest
import torch
from hypothesis import given, settings
from hypothesis import strategies as st

from swift_pyg.metrics import (
    ade_fde_sums,
    departure_result,
    departure_sums,
    displacement,
    horizon_indices,
    min_ade,
    min_fde,
    most_probable,
    rmse_per_step,
    squared_error_sums,
    top_k,
)


def test_rmse_per_step_is_masked():
    y = torch.zeros(3, 2, 2)
    pred = torch.tensor([[[3.0, 4.0], [0.0, 1.0]], [[0.0, 0.0], [0.0, 3.0]], [[100.0, 0.0], [100.0, 0.0]]])
    mask = torch.tensor([[True, True], [True, True], [False, False]])
    assert torch.allclose(rmse_per_step(pred, y, mask), torch.tensor([math.sqrt(25 / 2), math.sqrt(10 / 2)]))
    total, count = squared_error_sums(pred, y, mask)
    assert count.tolist() == [2, 2] and total.tolist() == [25.0, 10.0]
    assert torch.isnan(rmse_per_step(pred, y, torch.zeros_like(mask))).all()


@settings(max_examples=25, deadline=None)
@given(n=st.integers(3, 40), seed=st.integers(0, 10_000), split=st.integers(1, 2))
def test_departures_add_over_batches_and_match_numpy(n, seed, split):
    g = torch.Generator().manual_seed(seed)
    pred, ref, y = (torch.randn(n, 4, 2, generator=g) for _ in range(3))
    mask = torch.rand(n, 4, generator=g) > 0.2
    mask[:2, -1] = True  # at least two valid agents at the step
    parts = torch.arange(n).chunk(split)
    sums = sum(departure_sums(pred[i], ref[i], y[i], mask[i], step=-1) for i in parts)
    result = departure_result(sums)
    valid = mask[:, -1]
    a, b = (pred - ref)[valid, -1, 0].double(), (y - ref)[valid, -1, 0].double()
    assert result["predicted_std"] == pytest.approx(a.std(unbiased=False).item(), abs=1e-9)
    assert result["real_std"] == pytest.approx(b.std(unbiased=False).item(), abs=1e-9)
    assert result["correlation"] == pytest.approx(torch.corrcoef(torch.stack([a, b]))[0, 1].item(), abs=1e-6)


def test_a_prediction_of_the_real_future_departs_as_it_does_and_the_reference_not_at_all():
    y, ref = torch.randn(10, 3, 2), torch.randn(10, 3, 2)
    mask = torch.ones(10, 3, dtype=torch.bool)
    exact = departure_result(departure_sums(y, ref, y, mask, step=1))
    assert exact["correlation"] == pytest.approx(1.0) and exact["predicted_std"] == pytest.approx(exact["real_std"])
    still = departure_result(departure_sums(ref, ref, y, mask, step=1))
    assert still["predicted_std"] == 0.0 and math.isnan(still["correlation"])


def test_horizon_indices():
    assert horizon_indices([1, 2, 3, 4, 5], 5) == [4, 9, 14, 19, 24]
    assert horizon_indices([2, 4, 6], 2) == [3, 7, 11]


def test_min_ade_fde_over_modes_with_partial_futures():
    y = torch.zeros(2, 3, 2)
    y_mask = torch.tensor([[True, True, True], [True, True, False]])
    pred = torch.zeros(2, 2, 3, 2)
    pred[0, 0, :, 0] = torch.tensor([1.0, 2.0, 3.0])  # ADE 2, FDE 3
    pred[0, 1, :, 0] = torch.tensor([0.0, 0.0, 6.0])  # ADE 2, FDE 6
    pred[1, 0, :, 1] = torch.tensor([1.0, 1.0, 50.0])  # ADE 1, FDE 1 (step 3 masked)
    pred[1, 1, :, 1] = torch.tensor([4.0, 4.0, 0.0])  # ADE 4, FDE 4
    assert min_ade(pred, y, y_mask).item() == pytest.approx((2 + 1) / 2)
    assert min_fde(pred, y, y_mask).item() == pytest.approx((3 + 1) / 2)
    prob = torch.tensor([[0.1, 0.9], [0.2, 0.8]])
    assert min_fde(pred, y, y_mask, prob, k=1).item() == pytest.approx((6 + 4) / 2)
    assert torch.equal(most_probable(pred, prob), pred[:, 1])
    # Agents without any valid future step are not counted.
    _, _, count = ade_fde_sums(pred, y, torch.tensor([[True, True, True], [False, False, False]]))
    assert count == 1


@settings(max_examples=30, deadline=None)
@given(st.integers(1, 5), st.integers(1, 4), st.integers(1, 6), st.integers(0, 1000))
def test_min_over_modes_never_exceeds_any_single_mode(n, k, t, seed):
    g = torch.Generator().manual_seed(seed)
    pred, y = torch.randn(n, k, t, 2, generator=g), torch.randn(n, t, 2, generator=g)
    mask = torch.ones(n, t, dtype=torch.bool)
    best = min_ade(pred, y, mask)
    for mode in range(k):
        assert best <= min_ade(pred[:, mode : mode + 1], y, mask) + 1e-6
    assert displacement(pred, y).shape == (n, k, t)
    prob = torch.rand(n, k, generator=g)
    assert top_k(pred, prob, 1).shape == (n, 1, t, 2)
