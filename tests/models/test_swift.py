import dataclasses

import pytest
import torch
from torch_geometric.data import Batch

from swift_pyg.data import WindowConfig, regime_scenarios, scene_to_data, simulation_scenes
from swift_pyg.metrics import min_ade
from swift_pyg.models import SWIFT, SWIFTConfig
from swift_pyg.sim import simulate
from swift_pyg.smallworld import SmallWorldGraph, SmallWorldSpec

from ..conftest import kernel_or_not, use_kernels

TINY = SWIFTConfig(hidden=16, heads=2, modes=3, horizon=25, interaction_layers=2)
ABLATIONS = {
    "full": {},
    "without IR": {"pairwise": True},
    "without SE": {"static_encoder": False},
    "without DE": {"dynamic_encoder": False},
    "without hybrid decoder": {"hybrid_decoder": False},
    "fusion add": {"fusion": "add"},
    "fusion attention": {"fusion": "attention"},
    "decoder fusion add": {"decoder_fusion": "add"},
    "decoder fusion concat": {"decoder_fusion": "concat"},
    "online E_op, varphi 1": {"e_op": "online", "spec": SmallWorldSpec(varphi=1.0)},
    "without FRE": {"flow_regime_encoder": False},
    "phi_A with a 4x FFN": {"attention_ffn": 4},
    "without SWIN (radius graph)": {"graph": "radius"},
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
    model = SWIFT(dataclasses.replace(TINY, **switches), spec)
    batch = Batch.from_data_list(scenes[:4])
    loss = model.loss(batch, model(batch))
    loss["total"].backward()
    missing = [n for n, p in model.named_parameters() if p.grad is None or not torch.isfinite(p.grad).all()]
    assert not missing, missing


def test_overfits_a_small_batch(scenes):
    torch.manual_seed(0)
    model = SWIFT(dataclasses.replace(TINY, hidden=32))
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


def test_permuting_agents_permutes_predictions(scenes):
    torch.manual_seed(0)
    model = SWIFT(dataclasses.replace(TINY, graph="radius")).eval()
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
    online = SWIFT(dataclasses.replace(TINY, e_op="online"))
    assert torch.isfinite(online.loss(batch, online(batch))["interaction"])
    with pytest.raises(ValueError, match="graph must be"):
        SWIFTConfig(graph="knn")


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
