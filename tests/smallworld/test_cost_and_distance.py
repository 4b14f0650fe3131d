import numpy as np
import pytest
import torch
from hypothesis import given, settings
from hypothesis import strategies as st

from swift_pyg.smallworld import (
    agent_cost,
    characteristic_length,
    exhaustive_optimum,
    information_cost,
    scene_distances,
)


def line_scene(xs):
    pos = torch.tensor([[x, 0.0] for x in xs], dtype=torch.float64)
    return torch.cdist(pos, pos)[None]


def test_cost_by_hand():
    dist = line_scene([0.0, 1.0, 3.0])
    connected = torch.zeros(1, 3, 3, dtype=torch.bool)
    connected[0, 0, 1] = True  # agent 0 listens to agent 1
    cost = information_cost(dist, connected, alpha=0.5, beta=0.25, varphi=3.0)
    # agent 0: 0.5 * 1^3 + 0.25 * min(phi(2,0)=3, phi(2,1)=2)       = 0.5 + 0.5
    # agent 1: N empty -> isolation through itself: 0.25 * (1 + 2) = 0.75
    # agent 2: 0.25 * (3 + 2)                                        = 1.25
    assert torch.allclose(cost, torch.tensor([[1.0, 0.75, 1.25]], dtype=torch.float64))
    both = connected.clone()
    both[0, 0, 2] = True  # everyone connected: no isolation left
    assert information_cost(dist, both, 0.5, 0.25, 3.0)[0, 0] == pytest.approx(0.5 * (1 + 27))
    assert agent_cost(dist[0].numpy(), 0, [1], 0.5, 0.25, 3.0) == pytest.approx(1.0)


def test_padding_and_per_scene_weights():
    dist = torch.zeros(2, 4, 4, dtype=torch.float64)
    dist[0, :3, :3] = line_scene([0.0, 1.0, 3.0])[0]
    dist[1] = line_scene([0.0, 1.0, 2.0, 5.0])[0]
    valid = torch.tensor([[True, True, True, False], [True] * 4])
    connected = torch.zeros(2, 4, 4, dtype=torch.bool)
    connected[0, 0, 3] = True  # a link to padding is ignored
    cost = information_cost(dist, connected, torch.tensor([0.5, 0.1]), torch.tensor([0.25, 1.0]), 3.0, valid)
    assert cost[0, 3] == 0 and cost[0, 0] == pytest.approx(0.25 * (1 + 3))
    assert cost[1, 0] == pytest.approx(1.0 * (1 + 2 + 5))


def test_coincident_agents_have_defined_costs():
    dist = torch.zeros(1, 3, 3)
    cost = information_cost(dist, torch.ones(1, 3, 3, dtype=torch.bool), 0.5, 0.5, 3.0)
    assert torch.isfinite(cost).all() and (cost == 0).all()


def ngsim_like_scene(rng, n):
    """Vehicles on 3-5 lanes of 3.7 m over +-27 m, 4-30 m apart along the road."""
    lanes = rng.integers(3, 6)
    return np.stack((rng.uniform(-27, 27, n), rng.integers(0, lanes, n) * 3.7 + rng.normal(0, 0.3, n)), -1)


def normalised(pos: np.ndarray) -> np.ndarray:
    """Dimensionless distances of one scene at t0 (median nearest-neighbour scale)."""
    x = torch.from_numpy(np.repeat(pos[:, None], 2, 1)).double()
    x = torch.cat((x, torch.zeros_like(x)), -1)
    return scene_distances(x, torch.ones(len(pos), 2, dtype=torch.bool))[0][0].numpy()


def test_the_optimum_is_neither_empty_nor_complete_over_the_papers_ranges():
    rng = np.random.default_rng(0)
    scenes = [ngsim_like_scene(rng, n) for n in (6, 8, 10, 12) for _ in range(3)]
    degrees = {}
    for alpha in np.round(np.arange(0.1, 1.0, 0.2), 1):  # the paper's grid-search range [0.1, 0.9]
        for beta in np.round(np.arange(0.1, 1.0, 0.2), 1):
            density = np.array(
                [
                    exhaustive_optimum(normalised(pos), alpha, beta, 3.0)[0].sum() / (len(pos) * (len(pos) - 1))
                    for pos in scenes
                ]
            )  # edge density of E_op
            degrees[(alpha, beta)] = density.mean()
            assert 0 < density.mean() and density.max() < 1, (alpha, beta)
            if 0.4 <= alpha <= 0.9 and 0.4 <= beta <= 0.8:  # the paper's optimal ranges (Table flowadapt)
                assert ((0 < density) & (density < 1)).all(), f"empty or complete E_op at {alpha}, {beta}"
    # In raw metres (scale 1 m) with varphi = 3 the connection cost swamps the isolation cost.
    raw = []
    for pos in scenes:
        dist = torch.cdist(torch.from_numpy(pos), torch.from_numpy(pos)).numpy()
        raw.append(exhaustive_optimum(dist, 0.5, 0.5, 3.0)[0].sum(1).mean())
    assert np.mean(raw) < 0.2 < degrees[(0.5, 0.5)] * 5


def test_characteristic_length_is_the_median_nearest_neighbour_distance():
    dist = line_scene([0.0, 4.0, 10.0, 30.0]).float()
    valid = torch.ones(1, 4, dtype=torch.bool)
    # nearest: 4, 4, 6, 20 -> median of four (lower middle, torch's convention) = 4
    assert characteristic_length(dist, valid).item() == pytest.approx(4.0)
    # Coincident agents and single agents fall back to the 1 m floor.
    assert characteristic_length(torch.zeros(1, 3, 3), torch.ones(1, 3, dtype=torch.bool)).item() == 1.0
    assert characteristic_length(torch.zeros(1, 1, 1), torch.ones(1, 1, dtype=torch.bool)).item() == 1.0


@settings(max_examples=25, deadline=None)
@given(st.integers(1, 6), st.integers(2, 8), st.integers(0, 10_000))
def test_history_distance_averages_jointly_observed_steps(n, h, seed):
    g = torch.Generator().manual_seed(seed)
    x = torch.randn(n, h, 4, generator=g) * 10
    mask = torch.rand(n, h, generator=g) > 0.3
    mask[:, -1] = True
    dist, valid, _ = scene_distances(x, mask, distance="history", scale=1.0)
    for i in range(n):
        for j in range(n):
            both = mask[i] & mask[j]
            expected = torch.linalg.vector_norm(x[i, both, :2] - x[j, both, :2], dim=-1).mean()
            assert dist[0, i, j] == pytest.approx(float(expected), rel=1e-4, abs=1e-4)
    t0, _, _ = scene_distances(x, mask, scale=1.0)
    assert torch.allclose(t0[0], torch.cdist(x[:, -1, :2], x[:, -1, :2]), atol=1e-4)
    lateral = scene_distances(
        x, mask, scale=1.0, distance=lambda px, m: (px[:, :, -1, None, 1] - px[:, None, :, -1, 1]).abs()
    )
    assert torch.allclose(lateral[0][0], (x[:, -1, None, 1] - x[None, :, -1, 1]).abs(), atol=1e-5)


def test_bad_distance_inputs():
    x = torch.zeros(3, 2, 4)
    mask = torch.ones(3, 2, dtype=torch.bool)
    x[1, 1, 0] = float("nan")
    with pytest.raises(ValueError, match="non-finite"):
        scene_distances(x, mask)
    mask[1, 1] = False  # masked NaNs are not looked at
    dist, valid, length = scene_distances(x.nan_to_num(0.0), mask)
    assert torch.isfinite(dist).all() and length.item() == 1.0
    with pytest.raises(ValueError, match="distance must be"):
        scene_distances(x, mask, distance="manhattan")
    with pytest.raises(ValueError, match="scale must be"):
        scene_distances(x.nan_to_num(0.0), mask, scale=-1.0)
