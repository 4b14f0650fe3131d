import pytest
import torch
from torch_geometric.data import Batch

from swift_pyg.data import scene_to_data
from swift_pyg.models import ConstantVelocity, LSTMBaseline, MLPBaseline, Prediction
from swift_pyg.models.baselines import nearest_states

from ..data.test_scene import make_scene


def straight_line_data(velocity=(3.0, -1.0), h=16, t=25, dt=0.2):
    times = torch.arange(-h + 1, t + 1, dtype=torch.float64) * dt
    track = torch.tensor(velocity, dtype=torch.float64) * times[:, None]
    x = torch.cat((track[:h], torch.tensor(velocity).expand(h, 2)), -1)[None].numpy()
    return scene_to_data(make_scene(n=1, h=h, t=t, x=x, y=track[h:][None].numpy()))


def test_exact_on_constant_velocity_motion_for_every_agent_of_a_batch():
    batch = Batch.from_data_list([straight_line_data((3.0, -1.0)), straight_line_data((0.0, 20.0))])
    out = ConstantVelocity(horizon=25, dt=0.2)(batch)
    traj, prob = out.trajectory, out.prob
    assert isinstance(out, Prediction) and out.scale is None and out.edge_index is None
    assert traj.shape == (2, 1, 25, 2) and prob.shape == (2, 1)
    assert torch.allclose(traj[:, 0], batch.y, atol=1e-5)
    assert torch.equal(prob, torch.ones(2, 1))


def test_mean_velocity_over_history_steps():
    data = straight_line_data((2.0, 0.0))
    data.x[0, -1, 2:4] = torch.tensor([50.0, 50.0])  # a noisy last velocity
    traj = ConstantVelocity(velocity_steps=5)(data).trajectory
    assert torch.allclose(traj[0, 0], data.y[0], atol=1e-5)
    data.x_mask[0, -6] = False  # unobserved: falls back to the velocity features
    traj = ConstantVelocity(velocity_steps=5)(data).trajectory
    assert torch.allclose(traj[0, 0, 0], data.x[0, -1, :2] + 0.2 * torch.tensor([50.0, 50.0]))
    assert "velocity_steps=5" in repr(ConstantVelocity(velocity_steps=5))


@pytest.mark.parametrize(
    "make_model",
    [lambda: LSTMBaseline(hidden=32), lambda: MLPBaseline(hidden=64), lambda: MLPBaseline(neighbours=4, hidden=64)],
    ids=["lstm", "mlp", "mlp_neighbours"],
)
def test_trained_baselines_shapes_overfit_and_permutation(make_model):
    from swift_pyg.metrics import min_ade

    torch.manual_seed(0)
    datas = [straight_line_data((3.0, -1.0)), straight_line_data((10.0, 0.5))]
    for d in datas:
        d.target_mask = torch.ones(1, dtype=torch.bool)
    batch = Batch.from_data_list(datas)
    model = make_model()
    out = model(batch)
    assert isinstance(out, Prediction) and out.params is None and out.regime_logits is None
    traj, scale, prob = out.trajectory, out.scale, out.prob
    assert traj.shape == (2, 1, 25, 2) and scale.shape == (2, 1, 25, 2) and (scale > 0).all()
    assert torch.equal(prob, torch.ones(2, 1))
    optimizer = torch.optim.Adam(model.parameters(), lr=1e-2)
    start = min_ade(traj.detach(), batch.y, batch.y_mask).item()
    for _ in range(200):
        loss = model.loss(batch, model(batch))["total"]
        optimizer.zero_grad()
        loss.backward()
        optimizer.step()
    end = min_ade(model(batch)[0].detach(), batch.y, batch.y_mask).item()
    assert end < min(start / 3, 0.1), (start, end)  # the constant-velocity prior starts them close
    # One scene of two agents, swapped: the predictions swap.
    scene = scene_to_data(make_scene(n=3, seed=5))
    swapped = scene.clone()
    perm = torch.tensor([2, 0, 1])
    for key in ("x", "x_mask", "pos"):
        swapped[key] = scene[key][perm]
    with torch.no_grad():
        assert torch.allclose(model(swapped)[0], model(scene)[0][perm], atol=1e-5)


def test_nearest_states_are_relative_ordered_and_padded():
    state = torch.tensor([[0.0, 0, 10, 0], [5, 0, 12, 0], [-2, 0, 9, 0], [100, 0, 0, 0]])
    batch = torch.tensor([0, 0, 0, 1])  # the last agent alone in its scene
    near = nearest_states(state, batch, k=3)
    assert near.shape == (4, 3, 5)
    assert torch.equal(near[0, 0], torch.tensor([-2.0, 0, -1, 0, 1]))  # the nearest first
    assert torch.equal(near[0, 1], torch.tensor([5.0, 0, 2, 0, 1]))
    assert torch.equal(near[0, 2], torch.zeros(5))  # the scene has two others
    assert torch.equal(near[3], torch.zeros(3, 5))  # no one else in its scene


def test_only_the_mlp_with_neighbours_sees_them():
    scene = scene_to_data(make_scene(n=3, seed=5))
    moved = scene.clone()
    moved.x = scene.x.clone()
    moved.x[2, -1, :2] += 3.0  # agent 2 moves at t0: agent 0's input changes only through its neighbours
    torch.manual_seed(0)
    for neighbours, changes in ((0, False), (2, True)):
        model = MLPBaseline(neighbours=neighbours, hidden=32).eval()
        with torch.no_grad():
            a, b = model(scene).trajectory[0], model(moved).trajectory[0]
        assert (not torch.allclose(a, b)) == changes


@pytest.mark.reliability("silent acceptance", "clear error")
@pytest.mark.parametrize("model", [ConstantVelocity(), LSTMBaseline(hidden=8), MLPBaseline(neighbours=2)])
def test_a_non_finite_observed_input_is_an_error_naming_it(model):
    data = straight_line_data((2.0, 0.0))
    data.x[0, -1, 0] = float("nan")
    with pytest.raises(ValueError, match=r"x \(observed steps\) holds non-finite values"):
        model(data)
    data = straight_line_data((2.0, 0.0))
    data.x_mask[0, 0], data.x[0, 0] = False, float("nan")  # an unobserved step's value is never read
    assert torch.isfinite(model(data).trajectory).all()
