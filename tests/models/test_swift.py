import pytest
import torch
from torch_geometric.data import Batch
from torch_geometric.nn import MLP

from swift_pyg.data import WindowConfig, regime_scenarios, scene_to_data, simulation_scenes
from swift_pyg.metrics import min_ade
from swift_pyg.models import SWIFT, SWIFTAblations, SWIFTArchitecture, SWIFTConfig, SWIFTLoss
from swift_pyg.sim import simulate
from swift_pyg.smallworld import SmallWorldGraph, SmallWorldSpec, small_world_edges

from ..conftest import kernel_or_not, use_kernels

TINY = SWIFTConfig(SWIFTArchitecture(hidden=16, heads=2, modes=3, horizon=25, interaction_layers=2))
ABLATIONS = {
    "full": {},
    "without IR": {"ablations": {"pairwise": True}},
    "without SE": {"ablations": {"static_encoder": False}},
    "without DE": {"ablations": {"dynamic_encoder": False}},
    "without hybrid decoder": {"ablations": {"hybrid_decoder": False}},
    "fusion add": {"architecture": {"fusion": "add"}},
    "fusion attention": {"architecture": {"fusion": "attention"}},
    "decoder fusion add": {"architecture": {"decoder_fusion": "add"}},
    "decoder fusion concat": {"architecture": {"decoder_fusion": "concat"}},
    "online E_op, varphi 1": {"loss": {"e_op": "online"}, "spec": SmallWorldSpec(varphi=1.0)},
    "without FRE": {"ablations": {"flow_regime_encoder": False}},
    "phi_A with a 4x FFN": {"architecture": {"attention_ffn": 4}},
    "without SWIN (radius graph)": {"ablations": {"graph": "radius"}},
}


@pytest.fixture(scope="module")
def scenes():
    result = simulate(regime_scenarios(minutes=1.0)["congested"])
    found, _, _ = simulation_scenes(result, WindowConfig())
    transform = SmallWorldGraph(self_loops=False)
    return [transform(scene_to_data(s)) for s in [s for s in found if 3 <= s.num_agents <= 12][:6]]


def test_outputs_shapes_and_probabilities(scenes):
    torch.manual_seed(0)
    model = SWIFT(TINY)
    batch = Batch.from_data_list(scenes[:3])
    out = model(batch)
    n = batch.num_nodes
    assert out.trajectory.shape == (n, 3, 25, 2) and out.scale.shape == (n, 3, 25, 2)
    assert torch.allclose(out.prob.sum(-1), torch.ones(n)) and (out.scale > 0).all()
    assert out.regime_logits.shape == (3, 3) and ((out.params > 0) & (out.params < 1)).all()
    assert (batch.batch[out.edge_index[0]] == batch.batch[out.edge_index[1]]).all()


def test_masked_history_steps_change_nothing(scenes):
    torch.manual_seed(0)
    model = SWIFT(TINY).eval()
    batch = Batch.from_data_list(scenes[:2])
    batch.x_mask[0, :5] = False
    batch.x[0, :5] = 0.0
    changed = batch.clone()
    changed.x[0, :5] = 123.0
    with torch.no_grad():
        assert torch.allclose(model(batch).trajectory, model(changed).trajectory, atol=1e-5)


@pytest.mark.parametrize("name", ABLATIONS)
def test_every_parameter_gets_a_gradient(scenes, name):
    torch.manual_seed(0)
    switches = dict(ABLATIONS[name])
    spec = switches.pop("spec", SmallWorldSpec())
    model = SWIFT(TINY.replace(**switches), spec)
    batch = Batch.from_data_list(scenes[:4])
    out = model(batch)
    model.loss(batch, out)["total"].backward()
    missing = [n for n, p in model.named_parameters() if p.grad is None or not torch.isfinite(p.grad).all()]
    assert not missing, missing
    zero = [n for n, p in model.named_parameters() if not (p.grad != 0).any() and n not in SOFTMAX_INVARIANT]
    assert not zero, f"gradients zero by construction: {zero}"
    # The last layer of every MLP has no activation after it: each of its output rows must learn; gamma (row 2
    # of the Flow Regime Encoder's decoder) through the kept learned edges, if this batch keeps any.
    last = {f"{name}.lins.{len(m.lins) - 1}" for name, m in model.named_modules() if isinstance(m, MLP)}
    kept = out.edge_prob is not None and bool((out.edge_index[0] != out.edge_index[1]).any())
    gamma_row = (
        set() if kept else {"regime_encoder.decoder.lins.1.weight row 2", "regime_encoder.decoder.lins.1.bias row 2"}
    )
    rows = [f"{name} row {row}" for name, p in model.named_parameters() if name.rpartition(".")[0] in last
            and name not in SOFTMAX_INVARIANT for row in zero_gradient_rows(p)]  # fmt: skip
    rows = [r for r in rows if r not in gamma_row]
    assert not rows, f"output rows without a gradient: {rows}"


#: A bias that a softmax cancels (one bias shared by the K mode logits): its gradient is zero, legitimately.
#: Attention key biases (a softmax over the keys cancels them) and dead ReLU rows of hidden layers get zero or
#: tiny gradients too; the checks below are per tensor for those and per row only for output layers.
SOFTMAX_INVARIANT = ("mode_logit.lins.1.bias",)


def zero_gradient_rows(p) -> list[int]:
    """Rows (first axis) of a parameter whose gradient is exactly zero."""
    return (p.grad.reshape(p.size(0), -1) == 0).all(-1).nonzero().flatten().tolist()


def test_the_threshold_gamma_is_trained(scenes):
    """Eq. fre-encoders: the trajectory loss reaches gamma and the gamma row of the encoder's last layer."""
    torch.manual_seed(0)
    model = SWIFT(TINY)
    batch = Batch.from_data_list(scenes[:4])
    out = model(batch)
    # gamma reaches the trajectory loss through the kept edges between agents (the self-loops do not depend on it)
    assert (out.edge_index[0] != out.edge_index[1]).any()
    out.params.retain_grad()
    model.loss(batch, out)["trajectory"].backward()
    assert (out.params.grad[:, 2] != 0).any()
    last = model.regime_encoder.decoder.lins[-1]
    assert (last.weight.grad[2] != 0).any() and last.bias.grad[2] != 0


@pytest.mark.parametrize("on, reaches_gamma", [("probability", False), ("e_le", True)])
def test_the_interaction_loss_on_e_le_reaches_gamma(scenes, on, reaches_gamma):
    """The paper's L_c compares the thresholded E_le with E_op (through the straight-through surrogate), so it
    trains gamma too; on the probabilities before the threshold it leaves gamma to the trajectory loss."""
    torch.manual_seed(0)
    model = SWIFT(TINY.replace(loss={"interaction_loss_on": on}))
    batch = Batch.from_data_list(scenes[:4])
    out = model(batch)
    out.params.retain_grad()
    loss = model.loss(batch, out)["interaction"]
    loss.backward()
    assert ((out.params.grad[:, 2] != 0).any()) == reaches_gamma
    with torch.no_grad():  # the margin's sign is E_le: the candidates the forward pass kept
        margin = model.learner.margin(out.edge_prob, out.params[:, 2], batch.batch, out.candidates[1])
        kept = out.edge_index[:, out.edge_index[0] != out.edge_index[1]].size(1)
    assert int((margin > 0).sum()) == kept


def test_interaction_loss_on_is_checked():
    with pytest.raises(ValueError, match="interaction_loss_on"):
        SWIFTLoss(interaction_loss_on="edges")


def test_overfits_a_small_batch(scenes):
    torch.manual_seed(0)
    model = SWIFT(TINY.replace(architecture={"hidden": 32}))
    batch = Batch.from_data_list(scenes[:2])
    t = batch.target_mask
    optimizer = torch.optim.Adam(model.parameters(), lr=3e-3)

    def ade():
        with torch.no_grad():
            out = model(batch)
        return min_ade(out.trajectory[t], batch.y[t], batch.y_mask[t]).item()

    start = ade()
    for _ in range(250):
        loss = model.loss(batch, model(batch))["total"]
        optimizer.zero_grad()
        loss.backward()
        optimizer.step()
    assert ade() < start / 10, (start, ade())


@pytest.mark.parametrize("graph", ["learned", "radius"])
def test_permuting_agents_permutes_predictions(scenes, graph):
    """SWIFT is equivariant to the order of a scene's agents, with the learned graph (the candidates, E_le) as with
    the radius graph."""
    torch.manual_seed(0)
    model = SWIFT(TINY.replace(ablations={"graph": graph})).eval()
    data = scenes[0]
    perm = torch.randperm(data.num_nodes, generator=torch.Generator().manual_seed(1))
    permuted = data.clone()
    for key in ("x", "x_mask", "y", "y_mask", "pos", "target_mask", "agent_id"):
        permuted[key] = data[key][perm]
    inverse = torch.empty_like(perm)
    inverse[perm] = torch.arange(len(perm))
    permuted.edge_index = inverse[data.edge_index]
    with torch.no_grad():
        a, b = model(Batch.from_data_list([data])), model(Batch.from_data_list([permuted]))
    assert torch.allclose(b.trajectory, a.trajectory[perm], atol=1e-4)  # float32 sums in another order
    assert torch.allclose(b.prob, a.prob[perm], atol=1e-6)


def test_precomputed_e_op_is_required_or_online(scenes):
    model = SWIFT(TINY)
    batch = Batch.from_data_list(scenes[:2])
    del batch.edge_index
    with pytest.raises(ValueError, match="SmallWorldGraph"):
        model.loss(batch, model(batch))
    online = SWIFT(TINY.replace(loss={"e_op": "online"}))
    assert torch.isfinite(online.loss(batch, online(batch))["interaction"])
    with pytest.raises(ValueError, match="graph must be"):
        SWIFTAblations(graph="knn")


@kernel_or_not
def test_a_batch_of_single_agent_scenes_has_finite_losses(kernel, monkeypatch):
    """No pairs at all: the fused kernels and the PyTorch operations (as on CUDA) both handle them."""
    use_kernels(kernel, monkeypatch)
    from tests.data.test_scene import make_scene

    datas = [SmallWorldGraph(self_loops=False)(scene_to_data(make_scene(n=1, seed=s))) for s in range(3)]
    batch = Batch.from_data_list(datas)
    model = SWIFT(TINY)
    losses = model.loss(batch, model(batch))
    assert all(torch.isfinite(v) for v in losses.values()) and losses["interaction"] == 0
    losses["total"].backward()


def test_the_pytorch_path_equals_the_kernels_on_multi_agent_scenes(scenes, monkeypatch):
    """The path CUDA users get (no fused kernels), end to end: outputs, loss and every gradient."""
    batch = Batch.from_data_list(scenes[:4])
    assert batch.num_nodes > 2 * batch.num_graphs  # several agents per scene
    results = {}
    for kernel in (True, False):
        use_kernels(kernel, monkeypatch)
        torch.manual_seed(0)
        model = SWIFT(TINY)
        out = model(batch)
        loss = model.loss(batch, out)["total"]
        loss.backward()
        grads = {n: p.grad.clone() for n, p in model.named_parameters()}
        results[kernel] = (out.trajectory.detach(), out.edge_index, loss.detach(), grads)
    (traj_k, edges_k, loss_k, grads_k), (traj_t, edges_t, loss_t, grads_t) = results[True], results[False]
    assert edges_k.size(1) > 0 and torch.equal(edges_k, edges_t)
    torch.testing.assert_close(traj_k, traj_t, rtol=1e-4, atol=1e-4)
    torch.testing.assert_close(loss_k, loss_t, rtol=1e-4, atol=1e-4)
    for name, grad in grads_k.items():
        torch.testing.assert_close(grad, grads_t[name], rtol=1e-3, atol=1e-5, msg=name)


def test_double_backward_through_the_kernels_is_an_error(scenes, monkeypatch):
    use_kernels(True, monkeypatch)
    torch.manual_seed(0)
    model = SWIFT(TINY)
    batch = Batch.from_data_list(scenes[:2])
    loss = model.loss(batch, model(batch))["total"]
    grads = torch.autograd.grad(loss, list(model.parameters()), create_graph=True, allow_unused=True)
    second = sum(g.pow(2).sum() for g in grads if g is not None and g.requires_grad)
    with pytest.raises(RuntimeError, match="once_differentiable|twice"):
        second.backward()


def test_the_model_reads_its_length_scale_from_the_graph_spec(scenes):
    """A spec with another distance and scale gives the learned graph the length E_op was built in."""
    spec = SmallWorldSpec(distance="history", scale=7.5)
    model = SWIFT(TINY, spec).eval()
    batch = Batch.from_data_list(scenes[:3])
    seen = {}
    model.learner.register_forward_pre_hook(lambda module, args: seen.update(pos=args[1]))
    with torch.no_grad():
        model(batch)
    _, _, length = spec.distances(batch.x, batch.x_mask, batch.batch)
    assert torch.allclose(length, torch.full_like(length, 7.5))
    torch.testing.assert_close(seen["pos"], batch.pos / 7.5)
    default = SWIFT(TINY).eval()
    default.learner.register_forward_pre_hook(lambda module, args: seen.update(pos=args[1]))
    with torch.no_grad():
        default(batch)
    _, _, median = SmallWorldSpec().distances(batch.x, batch.x_mask, batch.batch)
    torch.testing.assert_close(seen["pos"], batch.pos / median[batch.batch, None])


def test_the_papers_two_swift_star_variants():
    from swift_pyg.models import PAPER_VARIANTS

    global_ = SWIFT(
        SWIFTConfig(
            SWIFTArchitecture(hidden=8, heads=2, modes=2), SWIFTAblations(**PAPER_VARIANTS["swift_star_global"])
        )
    )
    regime = SWIFT(
        SWIFTConfig(
            SWIFTArchitecture(hidden=8, heads=2, modes=2), SWIFTAblations(**PAPER_VARIANTS["swift_star_regime"])
        )
    )
    assert global_.learner is None and global_.regime_encoder is None  # without SWIN and the FRE
    assert regime.learner is not None and regime.regime_encoder is None  # without the FRE only


def test_e_op_lies_within_the_learners_candidates():
    """SWIFTArchitecture.candidates = 16 nearest: on dense simulated 100 m scenes every E_op edge links an agent to one
    of its 16 nearest (so L_c loses nothing to the cap)."""
    result = simulate(regime_scenarios(minutes=1.5)["congested"])
    found, _, _ = simulation_scenes(result, WindowConfig(neighbour_range=100.0, stride_sec=2.0))
    batch = Batch.from_data_list([scene_to_data(s) for s in found[:: max(1, len(found) // 64)][:64]])
    assert batch.num_nodes / batch.num_graphs > 16  # scenes larger than the cap
    j, i = small_world_edges(batch, self_loops=False, generator=torch.Generator().manual_seed(0))
    dist = torch.cdist(batch.pos, batch.pos)
    dist = dist.masked_fill(batch.batch[:, None] != batch.batch[None], float("inf")).fill_diagonal_(float("inf"))
    rank = (dist[i] < dist[i, j, None]).sum(-1)
    assert (rank < SWIFTArchitecture().candidates).float().mean() >= 0.99


@pytest.mark.parametrize("shape", [(3,), (2, 3)])
def test_graph_params_fix_alpha_beta_gamma(scenes, shape):
    """``forward(data, graph_params)`` replaces the Flow Regime Encoder's (alpha, beta, gamma), as the
    tab:flowadapt grid needs; the regime logits are still the encoder's."""
    torch.manual_seed(0)
    model = SWIFT(TINY).eval()
    batch = Batch.from_data_list(scenes[:2])
    free = model(batch)
    fixed = model(batch, torch.tensor([0.2, 0.3, 0.4]).expand(shape))
    assert torch.allclose(fixed.params, torch.tensor([[0.2, 0.3, 0.4]] * 2))
    assert not torch.allclose(free.params, fixed.params)
    assert torch.allclose(fixed.regime_logits, free.regime_logits)


def test_the_papers_estimator_predicts_the_same_and_trains_dropped_candidates(scenes):
    """straight_through="every": the same predictions and E_le as the kept estimator (dropped candidates pass
    messages weighted 0), while the trajectory loss now reaches the probabilities of dropped candidates too."""
    torch.manual_seed(0)
    kept = SWIFT(TINY)
    every = SWIFT(TINY.replace(architecture={"straight_through": "every"}))
    every.load_state_dict(kept.state_dict())
    batch = Batch.from_data_list(scenes[:4])
    with torch.no_grad():  # a threshold that drops half the candidates (at initialisation it drops none)
        gamma = kept(batch, graph_params=torch.tensor([0.5, 0.5, 0.0])).edge_prob.median()
    params = torch.stack((torch.tensor(0.5), torch.tensor(0.5), gamma))
    dropped = {}
    for name, model in (("kept", kept), ("every", every)):
        out = model(batch, graph_params=params)
        out.edge_prob.retain_grad()
        model.loss(batch, out)["trajectory"].backward()
        margin = model.learner.margin(out.edge_prob, params[2], batch.batch, out.candidates[1]).detach()
        dropped[name], results = out.edge_prob.grad[margin <= 0], (out.trajectory.detach(), out.edge_index)
        if name == "kept":
            reference = results
    assert torch.allclose(results[0], reference[0], atol=1e-5) and torch.equal(results[1], reference[1])
    assert dropped["kept"].numel() > 0 and (dropped["kept"] == 0).all() and (dropped["every"] != 0).any()
    with pytest.raises(ValueError, match="straight_through"):
        SWIFTArchitecture(straight_through="all")


def test_gamma_gradients_name_each_terms_pull(scenes):
    """The diagnostic of the convergence issue: each weighted loss term's gradient norm on gamma, none for a model
    whose gamma is fixed."""
    torch.manual_seed(0)
    batch = Batch.from_data_list(scenes[:4])
    norms = SWIFT(TINY).gamma_gradients(batch)
    assert set(norms) == {"trajectory", "regime", "interaction"} and norms["regime"] == 0.0
    assert norms["trajectory"] > 0 and norms["interaction"] > 0
    assert SWIFT(TINY.replace(ablations={"flow_regime_encoder": False})).gamma_gradients(batch) == {}
