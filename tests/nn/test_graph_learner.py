import numpy as np
import pytest
import torch
from hypothesis import given, settings
from hypothesis import strategies as st
from torch_geometric.data import Batch
from torch_geometric.utils import to_dense_batch

from swift_pyg.data import WindowConfig, regime_scenarios, scene_to_data, simulation_scenes
from swift_pyg.edges import complete_edges
from swift_pyg.losses import interaction_loss
from swift_pyg.metrics import edge_f1
from swift_pyg.nn import AdaptiveGraphLearner, InteractionReasoning
from swift_pyg.nn.fused import FusedPairLayer
from swift_pyg.nn.graph_learner import pair_context, pair_layer
from swift_pyg.sim import simulate
from swift_pyg.smallworld import scene_distances, small_world_edges

from ..conftest import kernel_or_not, requires_kernel, use_kernels


def test_straight_through_edges_carry_gradients_to_the_mlp():
    torch.manual_seed(0)
    learner = AdaptiveGraphLearner(4, 16)
    h, pos = torch.randn(7, 4), torch.randn(7, 2) * 3
    out = learner(h, pos, None, 0.5, 0.5, 0.0)  # keep everything: E_le = all candidates and the self-loops
    loops = torch.arange(7).repeat(2, 1)
    assert out.candidates.size(1) == 7 * 6 and torch.equal(out.edge_index, torch.cat((out.candidates, loops), 1))
    assert torch.allclose(out.edge_weight, torch.ones_like(out.edge_weight))  # hard in the forward pass
    out.edge_weight.sum().backward()
    assert all(p.grad is not None and p.grad.abs().sum() > 0 for p in learner.head.parameters())
    none = learner(h, pos, None, 0.5, 0.5, 1.0)
    assert torch.equal(none.edge_index, loops)  # e_ii = 1 stays


def test_the_threshold_gets_a_gradient_through_the_kept_edges_only():
    """The surrogate sigma((p - gamma) / tau) of the backward pass reaches gamma (zero under the straight-through
    estimator on p alone); dropped candidates carry nothing."""
    torch.manual_seed(0)
    learner = AdaptiveGraphLearner(4, 16, self_loops=False, tau=0.1)
    h, pos, batch = torch.randn(8, 4), torch.randn(8, 2) * 3, torch.tensor([0] * 4 + [1] * 4)
    threshold = float(learner(h, pos, batch, 0.5, 0.5, 0.0).prob.median())  # keeps about half
    gamma = torch.full((2,), threshold, requires_grad=True)
    out = learner(h, pos, batch, 0.5, 0.5, gamma)
    kept = out.prob > threshold
    assert 0 < kept.sum() < kept.numel() and out.edge_index.size(1) == kept.sum()
    out.edge_weight.sum().backward()
    scene = batch[out.candidates[1][kept]]
    margin = (out.prob[kept] - threshold) / 0.1
    expected = -(torch.sigmoid(margin) * (1 - torch.sigmoid(margin)) / 0.1)
    assert torch.allclose(gamma.grad, torch.zeros(2).index_add_(0, scene, expected.detach()), atol=1e-6)
    assert (gamma.grad != 0).all()


def test_an_isolated_agent_reads_its_own_history():
    """e_ii = 1 in E_le: with no learned edge, F_i still depends on the agent's own features (biases only before)."""
    torch.manual_seed(0)
    learner, reasoning = AdaptiveGraphLearner(4, 8), InteractionReasoning(4, 8, 8)
    h, pos = torch.randn(5, 4), torch.randn(5, 2) * 3
    f_i = []
    for x in (h, h + torch.tensor([1.0, 0, 0, 0])):
        graph = learner(x, pos, None, 0.5, 0.5, 1.0)  # gamma 1 keeps no candidate
        f_i.append(reasoning(x, graph.edge_index, graph.edge_weight))
    assert not torch.allclose(f_i[0], f_i[1])
    assert torch.allclose(f_i[0], reasoning(h, torch.arange(5).repeat(2, 1)))  # each agent alone with itself
    without = AdaptiveGraphLearner(4, 8, self_loops=False)
    bias_only = [reasoning(x, without(x, pos, None, 0.5, 0.5, 1.0).edge_index) for x in (h, h + 1)]
    assert torch.allclose(bias_only[0], bias_only[1])  # the departure this fixes


@kernel_or_not
def test_first_layers_are_linear_layers_over_the_concatenated_pair_features(kernel, monkeypatch):
    """The learner sums per-agent projections and composes the head's first layer with the encoders' second
    layers; that is the MLP over [h_i; h_j; rel; d; d^3] (local) and [h_i; h_j; scene mean; pair context]
    (global) with the concatenated weights, values and gradients."""
    use_kernels(kernel, monkeypatch)
    torch.manual_seed(0)
    learner = AdaptiveGraphLearner(5, 8)
    h, pos, batch = torch.randn(7, 5), torch.randn(7, 2) * 3, torch.tensor([0, 0, 0, 1, 1, 1, 1])
    out = learner(h, pos, batch, alpha=0.3, beta=0.7, gamma=0.5)
    j, i = out.candidates
    rel = pos[j] - pos[i]
    d = rel.norm(dim=-1, keepdim=True)
    mean = torch.stack([h[batch == b].mean(0) for b in (0, 1)])[batch[i]]
    k = learner.hidden
    w_local = torch.cat((learner.target.weight[:k], learner.source.weight[:k], learner.local_pair.weight), 1)
    w_global = torch.cat(
        (learner.target.weight[k:], learner.source.weight[k:], learner.scene.weight, learner.global_pair.weight), 1
    )
    local = torch.relu(torch.cat((h[i], h[j], rel, d, d**3), -1) @ w_local.T + learner.target.bias[:k])
    global_ = torch.relu(
        torch.cat((h[i], h[j], mean, context_of_pairs(pos, batch, out.candidates)), -1) @ w_global.T
        + learner.target.bias[k:]
    )
    logit = learner.head(0.3 * learner.local_out(local) + 0.7 * learner.global_out(global_)).squeeze(-1)
    assert torch.allclose(out.prob, torch.sigmoid(logit), atol=1e-6)
    weights = torch.randn(out.prob.shape)
    params = list(learner.parameters())
    for a, b in zip(
        torch.autograd.grad((out.prob * weights).sum(), params),
        torch.autograd.grad((torch.sigmoid(logit) * weights).sum(), params),
    ):
        assert torch.allclose(a, b, atol=1e-6)


def context_of_pairs(pos, batch, pairs):
    """pair_context read at each pair (j -> i) of ``pairs``."""
    dense, valid = to_dense_batch(pos, batch)
    slot = torch.arange(batch.numel()) - torch.searchsorted(batch, batch)  # position within its scene
    j, i = pairs
    return pair_context(torch.cdist(dense, dense), valid, batch[i], slot[i], slot[j])


def pair_layer_inputs(dtype=torch.float64, agents=6, pairs=20, channels=8, features=3, groups=2, seed=0):
    g = torch.Generator().manual_seed(seed)
    tensors = [
        torch.randn(*shape, generator=g, dtype=dtype)
        for shape in ((agents, channels), (agents, channels), (pairs, features), (channels, features))
    ]
    i, j = torch.randint(0, agents, (2, pairs), generator=g)  # repeated indices: the backward must add them up
    return tensors[:4] + [i, j, torch.rand(pairs, groups, generator=g, dtype=dtype)]


@requires_kernel
def test_fused_pair_layer_equals_its_pytorch_operations(monkeypatch):
    inputs = pair_layer_inputs()
    differentiable = [t.requires_grad_() for k, t in enumerate(inputs) if k not in (4, 5)]
    assert torch.autograd.gradcheck(FusedPairLayer.apply, inputs)
    fused = FusedPairLayer.apply(*inputs)
    monkeypatch.setattr("swift_pyg.kernels.available", lambda tensor, reduced_precision=False: False)
    reference = pair_layer(*inputs)
    target, source, geometry, weight, i, j, scale = inputs
    by_hand = torch.relu(target[i] + source[j] + geometry @ weight.T) * scale.repeat_interleave(4, 1)
    assert torch.allclose(reference, by_hand, atol=1e-12) and torch.allclose(fused, by_hand, atol=1e-12)
    grad = torch.randn_like(fused)
    for a, b in zip(
        torch.autograd.grad(fused, differentiable, grad), torch.autograd.grad(reference, differentiable, grad)
    ):
        assert torch.allclose(a, b, atol=1e-12)


@requires_kernel
def test_fused_pair_layer_in_mixed_precision():
    inputs = pair_layer_inputs(torch.float32, agents=30, pairs=400, channels=32)
    reference = FusedPairLayer.apply(*inputs)
    half = [t.bfloat16() if k in (0, 1) else t for k, t in enumerate(inputs)]  # as autocast's linear layers give
    out = FusedPairLayer.apply(*half)
    assert out.dtype == torch.bfloat16 and torch.allclose(out.float(), reference, atol=0.05)


def test_per_scene_parameters_and_radius_candidates():
    learner = AdaptiveGraphLearner(2, 8, radius=2.0)
    pos = torch.tensor([[0.0, 0.0], [1.0, 0.0], [5.0, 0.0], [0.0, 0.0], [0.5, 0.0]])
    batch = torch.tensor([0, 0, 0, 1, 1])
    out = learner(
        torch.randn(5, 2),
        pos,
        batch,
        alpha=torch.tensor([0.2, 0.8]),
        beta=torch.tensor([0.9, 0.1]),
        gamma=torch.tensor([0.0, 1.0]),
    )
    assert sorted(map(tuple, out.candidates.t().tolist())) == [(0, 1), (1, 0), (3, 4), (4, 3)]
    learned = out.edge_index[:, out.edge_index[0] != out.edge_index[1]]
    assert sorted(map(tuple, learned.t().tolist())) == [(0, 1), (1, 0)]  # gamma 1 drops scene 1


@settings(max_examples=25, deadline=None)
@given(st.lists(st.integers(1, 6), min_size=1, max_size=4), st.integers(0, 2**16))
def test_pair_context_is_its_definition_per_pair(sizes, seed):
    """Scenes of different sizes (padding in the dense layout) against the definition, pair by pair."""
    pos = torch.randn(sum(sizes), 2, generator=torch.Generator().manual_seed(seed), dtype=torch.float64) * 5
    batch = torch.repeat_interleave(torch.arange(len(sizes)), torch.tensor(sizes))
    pairs = complete_edges(pos, batch)
    ctx = context_of_pairs(pos, batch, pairs)
    for (j, i), (gain, rank) in zip(pairs.t().tolist(), ctx.tolist()):
        scene = (batch == batch[i]).nonzero().squeeze(1)
        to_i, to_j = (pos[scene] - pos[i]).norm(dim=1), (pos[scene] - pos[j]).norm(dim=1)
        assert gain == pytest.approx((to_i - to_j).clamp(min=0).mean().item(), abs=1e-12)
        assert rank == (to_i < to_i[scene == j]).sum().item() - 1


def test_pair_context_by_hand():
    pos = torch.tensor([[0.0, 0.0], [1.0, 0.0], [3.0, 0.0]])
    ctx = context_of_pairs(pos, torch.zeros(3, dtype=torch.long), torch.tensor([[1, 2], [0, 0]]))
    # j = 1 for i = 0: w = 2 is 3 from i and 2 from j -> (0 + 1 + 1) / 3; j is i's nearest (rank 0).
    assert torch.allclose(ctx[0], torch.tensor([2 / 3, 0.0]))
    assert torch.allclose(ctx[1], torch.tensor([(0 + 0 + 3) / 3, 1.0]))


@pytest.mark.parametrize("on", ["probability", "e_le"])
def test_learns_to_reproduce_e_op_on_simulator_scenes(on):
    """L_c on the probabilities, or (SWIFT's default) on E_le relaxed, sigma((p - gamma) / tau) with gamma learned
    beside the learner: either way E_le comes to reproduce E_op."""
    torch.manual_seed(0)
    result = simulate(regime_scenarios(minutes=1.0)["congested"])
    scenes, _, _ = simulation_scenes(result, WindowConfig())
    rng = np.random.default_rng(0)
    scenes = [s for s in scenes if s.num_agents >= 3]
    batch = Batch.from_data_list([scene_to_data(scenes[i]) for i in rng.choice(len(scenes), 128, replace=False)])
    target = small_world_edges(batch, self_loops=False, generator=torch.Generator().manual_seed(0))
    _, _, length = scene_distances(batch.x, batch.x_mask, batch.batch)
    scale = length[batch.batch, None]
    nearest = (
        torch.cdist(batch.pos, batch.pos)
        + 1e9 * (batch.batch[:, None] != batch.batch[None])
        + 1e9 * torch.eye(batch.num_nodes)
    ).amin(1, keepdim=True)
    h = torch.cat((batch.x[:, -1, 2:4] / 10, nearest.clamp(max=100.0) / scale), -1)
    pos = batch.pos / scale  # the units E_op was built in
    learner = AdaptiveGraphLearner(3, 64)
    threshold = torch.nn.Parameter(torch.zeros(()))  # gamma = sigmoid(threshold), 0.5 at the start
    optimizer = torch.optim.Adam([*learner.parameters(), threshold], lr=1e-2)
    schedule = torch.optim.lr_scheduler.OneCycleLR(optimizer, max_lr=1e-2, total_steps=600)
    losses = []
    for _ in range(600):
        gamma = torch.sigmoid(threshold)
        out = learner(h, pos, batch.batch, 0.5, 0.5, gamma)
        prob = out.prob if on == "probability" else torch.sigmoid(learner.margin(out.prob, gamma, batch.batch,
                                                                                 out.candidates[1]))  # fmt: skip
        loss = interaction_loss(prob, out.candidates, target, batch.num_nodes)
        optimizer.zero_grad()
        loss.backward()
        optimizer.step()
        schedule.step()
        losses.append(loss.item())
    assert losses[-1] < 0.3 * losses[0]
    assert edge_f1(out.edge_index, target, batch.num_nodes) > 0.9


def test_candidates_among_the_nearest_agents():
    """max_candidates: the pairs grow as N k, each agent's k nearest of its scene; the probabilities of those
    pairs are the ones of the uncapped learner."""
    torch.manual_seed(0)
    h, pos, batch = torch.randn(30, 4), torch.randn(30, 2) * 10, torch.tensor([0] * 20 + [1] * 10)
    full, capped = AdaptiveGraphLearner(4, 8), AdaptiveGraphLearner(4, 8, max_candidates=5)
    capped.load_state_dict(full.state_dict())
    out_full, out = full(h, pos, batch, 0.5, 0.5, 0.5), capped(h, pos, batch, 0.5, 0.5, 0.5)
    assert out.candidates.size(1) == 30 * 5 and (torch.bincount(out.candidates[1], minlength=30) == 5).all()
    j, i = out.candidates
    dist = torch.cdist(pos, pos).masked_fill(batch[:, None] != batch[None], float("inf")).fill_diagonal_(float("inf"))
    assert (dist[i, j] <= dist.topk(5, largest=False).values[i, -1] + 1e-6).all()
    key = out_full.candidates[0] * 30 + out_full.candidates[1]
    lookup = dict(zip(key.tolist(), out_full.prob.tolist()))
    expected = torch.tensor([lookup[int(a) * 30 + int(b)] for a, b in out.candidates.t()])
    assert torch.allclose(out.prob, expected, atol=1e-6)


def test_the_estimator_over_every_candidate_passes_gradient_to_dropped_candidates():
    """straight_through="every" (the paper's estimator): every candidate passes its message weighted 1 or 0,
    E_le (``kept()``) is the kept estimator's, the messages are the same, and a loss on them reaches the
    probabilities of dropped candidates too, where the kept estimator reaches those of E_le only."""
    torch.manual_seed(0)
    h, pos, batch = torch.randn(24, 8), torch.randn(24, 2) * 3, torch.tensor([0] * 14 + [1] * 10)
    kept = AdaptiveGraphLearner(8, 16, max_candidates=6)
    every = AdaptiveGraphLearner(8, 16, max_candidates=6, straight_through="every")
    every.load_state_dict(kept.state_dict())
    torch.manual_seed(1)
    conv = InteractionReasoning(8, 8, 8, 2)  # the three adjacencies, two layers
    messages, dropped = {}, {}
    for name, learner in (("kept", kept), ("every", every)):
        out = learner(h, pos, batch, 0.5, 0.5, 0.6)
        out.prob.retain_grad()
        y = conv(h, out.edge_index, out.edge_weight)
        (y**2).sum().backward()
        messages[name], grad = y.detach(), out.prob.grad
        keep = learner.margin(out.prob, 0.6, batch, out.candidates[1]).detach() > 0
        dropped[name] = grad[~keep]
        assert 0 < int(keep.sum()) < keep.numel() and (grad[keep] != 0).any()
        if name == "every":
            weight = out.edge_weight.detach()  # 0 exactly for a dropped candidate, 1 to rounding for a kept one
            assert ((weight == 0) | ((weight - 1).abs() < 1e-6)).all() and (weight == 0).any()
            assert torch.equal(out.kept(), kept(h, pos, batch, 0.5, 0.5, 0.6).edge_index)
    assert torch.allclose(messages["every"], messages["kept"], atol=1e-6)
    assert (dropped["kept"] == 0).all() and (dropped["every"] != 0).any()
    with pytest.raises(ValueError, match="straight_through"):
        AdaptiveGraphLearner(8, straight_through="all")
