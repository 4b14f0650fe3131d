import numpy as np
import pytest
import torch

from swift_pyg import kernels
from swift_pyg.edges import to_edge_index
from swift_pyg.smallworld import AnnealSchedule, anneal, anneal_reference, exhaustive_optimum, information_cost

from ..conftest import requires_kernel


def random_scene(rng, n):
    pos = rng.uniform(0, 1, (n, 2)) * [50, 11]
    d = np.linalg.norm(pos[:, None] - pos[None], axis=-1)
    nearest = np.sort(d + np.eye(n) * 1e9, 1)[:, 0]
    return d / max(np.median(nearest), 1.0)


def pad(scenes):
    n = max(len(d) for d in scenes)
    dist = torch.zeros(len(scenes), n, n, dtype=torch.float64)
    valid = torch.zeros(len(scenes), n, dtype=torch.bool)
    for b, d in enumerate(scenes):
        dist[b, : len(d), : len(d)] = torch.from_numpy(d)
        valid[b, : len(d)] = True
    return dist, valid


def test_incremental_costs_equal_recomputed_costs_along_the_run():
    rng = np.random.default_rng(0)
    dist, valid = pad([random_scene(rng, n) for n in (1, 2, 5, 9, 30)])
    for step in (0, 1, 7, 40):
        connected, final, trace = anneal(
            dist,
            valid,
            0.4,
            0.7,
            3.0,
            AnnealSchedule(iterations=step),
            torch.Generator().manual_seed(3),
            return_trace=True,
        )
        assert torch.allclose(trace[-1][valid], final[valid], rtol=1e-12, atol=1e-9)
        assert torch.allclose(final, information_cost(dist, connected, 0.4, 0.7, 3.0, valid))
        assert not connected[~valid].any() and not connected.transpose(1, 2)[~valid].any()
        assert not torch.diagonal(connected, dim1=1, dim2=2).any()


def test_reaches_the_exhaustive_optimum_for_95_percent_of_agents():
    rng = np.random.default_rng(1)
    scenes = [random_scene(rng, int(rng.integers(2, 13))) for _ in range(60)]
    dist, valid = pad(scenes)
    for alpha, beta in ((0.45, 0.55), (0.75, 0.75), (0.85, 0.45)):  # the paper's regimes
        _, cost = anneal(dist, valid, alpha, beta, 3.0, generator=torch.Generator().manual_seed(0))
        gaps = np.concatenate(
            [
                (cost[b, : len(d)].numpy() - best) / best
                for b, d in enumerate(scenes)
                for best in [exhaustive_optimum(d, alpha, beta, 3.0)[1]]
            ]
        )
        assert (gaps <= 0.01).mean() >= 0.95, (alpha, beta, (gaps <= 0.01).mean())
        assert gaps.min() >= -1e-9  # nothing beats the optimum


def test_matches_the_per_agent_reference_in_distribution():
    rng = np.random.default_rng(2)
    d = random_scene(rng, 6)
    schedule = AnnealSchedule(iterations=12)  # short: the final cost still varies between runs
    runs = 400
    dist = torch.from_numpy(d)[None].repeat(runs, 1, 1)
    _, batched = anneal(dist, None, 0.5, 0.5, 3.0, schedule, torch.Generator().manual_seed(0))
    reference = np.stack(
        [anneal_reference(d, 0.5, 0.5, 3.0, schedule, np.random.default_rng(s))[1] for s in range(runs)]
    )
    batched = batched.numpy()
    for i in range(6):
        a, b = batched[:, i], reference[:, i]
        se = np.sqrt(a.var() / runs + b.var() / runs) + 1e-12
        assert abs(a.mean() - b.mean()) < 4 * se, (i, a.mean(), b.mean())
        values = np.unique(np.round(np.concatenate((a, b)), 9))
        pa = np.array([(np.round(a, 9) == v).mean() for v in values])
        pb = np.array([(np.round(b, 9) == v).mean() for v in values])
        assert 0.5 * np.abs(pa - pb).sum() < 0.15  # total variation distance of the final costs


def test_theorem_1_bound_holds_empirically():
    rng = np.random.default_rng(3)
    d = random_scene(rng, 7)
    _, best, costs = exhaustive_optimum(d, 0.5, 0.5, 3.0)
    runs = 3000
    dist = torch.from_numpy(d)[None].repeat(runs, 1, 1)

    def check(cost_per_run, temperature, eps):
        for i in range(7):
            bound = (costs[i] > best[i] + eps).sum() * np.exp(-eps / temperature)
            if bound >= 1:
                continue
            frac = (cost_per_run[:, i] - best[i] > eps).mean()
            slack = 3 * np.sqrt(max(bound, 1 / runs) * (1 - min(bound, 1)) / runs)
            assert frac <= bound + slack, (temperature, eps, i, frac, bound)
        return True

    # At a fixed temperature the chain settles into its stationary distribution.
    for temperature in (0.1, 0.2):
        _, cost = anneal(
            dist,
            None,
            0.5,
            0.5,
            3.0,
            AnnealSchedule(t0=temperature, eta=1.0, iterations=400),
            torch.Generator().manual_seed(1),
        )
        for eps in (0.3, 0.6, 1.0):
            check(cost.numpy(), temperature, eps)
    # Along the default schedule, at iteration k with T_k = eta^k T0.
    schedule = AnnealSchedule()
    _, _, trace = anneal(dist, None, 0.5, 0.5, 3.0, schedule, torch.Generator().manual_seed(2), return_trace=True)
    for k in (100, 150, 200, 300):
        for eps in (0.1, 0.5):
            check(trace[k].numpy(), schedule.t0 * schedule.eta**k, eps)


def test_deterministic_under_a_seed():
    rng = np.random.default_rng(4)
    dist, valid = pad([random_scene(rng, n) for n in (4, 20, 35)])
    a = anneal(
        dist, valid, 0.5, 0.5, 3.0, generator=torch.Generator().manual_seed(5), schedule=AnnealSchedule(iterations=50)
    )
    b = anneal(
        dist, valid, 0.5, 0.5, 3.0, generator=torch.Generator().manual_seed(5), schedule=AnnealSchedule(iterations=50)
    )
    c = anneal(
        dist, valid, 0.5, 0.5, 3.0, generator=torch.Generator().manual_seed(6), schedule=AnnealSchedule(iterations=50)
    )
    assert torch.equal(a[0], b[0]) and torch.equal(a[1], b[1])
    assert not torch.equal(a[0], c[0])


@requires_kernel
@pytest.mark.parametrize("dtype", [torch.float64, torch.float32])
def test_fused_cpu_chains_equal_the_tensor_loop(monkeypatch, dtype):
    rng = np.random.default_rng(7)
    dist, valid = pad([random_scene(rng, n) for n in (1, 3, 12, 40)])
    dist = dist.to(dtype)
    alpha, beta = torch.tensor([0.4, 0.5, 0.8, 0.45]), torch.tensor([0.6, 0.5, 0.4, 0.55])
    for init in ("empty", "nearest"):
        schedule = AnnealSchedule(iterations=120, init=init)
        fused = anneal(dist, valid, alpha, beta, 2.0, schedule, torch.Generator().manual_seed(9))
        with monkeypatch.context() as m:
            m.setattr(kernels, "available", lambda tensor: False)
            loop = anneal(dist, valid, alpha, beta, 2.0, schedule, torch.Generator().manual_seed(9))
        assert torch.equal(fused[0], loop[0]) and torch.allclose(fused[1], loop[1])


def test_degenerate_scenes_give_defined_results():
    # One agent, coincident agents, and a scene of padding only (all agents masked).
    dist = torch.zeros(3, 4, 4)
    valid = torch.tensor([[True, False, False, False], [True] * 4, [False] * 4])
    connected, cost = anneal(dist, valid, 0.5, 0.5, 3.0, generator=torch.Generator().manual_seed(0))
    assert torch.isfinite(cost).all() and (cost == 0).all()
    assert not connected[0].any() and not connected[2].any()
    edges = to_edge_index(connected, valid, self_loops=True)
    assert edges.max() < 5 and (edges[:, edges[0] == 0] == 0).all()  # agent 0 of scene 0 only loops on itself
    with pytest.raises(ValueError, match="NaN"):
        anneal(torch.full((1, 2, 2), float("nan")), None, 0.5, 0.5, 3.0)
    with pytest.raises(ValueError, match="first slots"):
        anneal(torch.zeros(1, 3, 3), torch.tensor([[False, True, True]]), 0.5, 0.5, 3.0)
    with pytest.raises(ValueError, match=r"\[B, N, N\]"):
        anneal(torch.zeros(3, 3), None, 0.5, 0.5, 3.0)
    with pytest.raises(ValueError, match="eta"):
        AnnealSchedule(eta=1.5)


def test_nearest_initialisation_and_per_scene_weights():
    rng = np.random.default_rng(5)
    dist, valid = pad([random_scene(rng, 8), random_scene(rng, 8)])
    start, cost = anneal(dist, valid, 0.5, 0.5, 3.0, schedule=AnnealSchedule(iterations=0, init="nearest"))
    assert (start.sum(-1) == 1).all()
    assert torch.equal(start[0].double().argmax(-1), (dist[0] + torch.eye(8) * 1e9).argmin(-1))
    connected, _ = anneal(
        dist, valid, torch.tensor([0.1, 0.9]), torch.tensor([0.9, 0.1]), 3.0, generator=torch.Generator().manual_seed(0)
    )
    assert connected[0].sum() > connected[1].sum()  # cheap links, costly isolation -> more edges


def test_edge_index_convention_in_batch_numbering():
    connected = torch.zeros(2, 3, 3, dtype=torch.bool)
    connected[0, 0, 1] = True  # scene 0: agent 0 is influenced by agent 1
    connected[1, 1, 0] = True  # scene 1 (two agents): agent 1 influenced by agent 0
    valid = torch.tensor([[True, True, True], [True, True, False]])
    edges = to_edge_index(connected, valid)
    assert edges.tolist() == [[1, 3], [0, 4]]  # source j -> target i, scene 1 starts at node 3
    loops = to_edge_index(connected, valid, self_loops=True)
    assert loops.size(1) == 2 + 5
