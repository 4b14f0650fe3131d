import numpy as np
import pytest
import torch
from hypothesis import given, settings
from hypothesis import strategies as st
from torch_geometric.data import Batch
from torch_geometric.loader import DataLoader

from swift_pyg.data import AgentFrame, Scene, SceneError, scene_to_data, to_world
from swift_pyg.data.frame import heading_at_t0, move_to_frame


def make_scene(n=3, h=16, t=25, seed=0, **changes):
    rng = np.random.default_rng(seed)
    pos = np.cumsum(rng.normal(size=(n, h, 2)), 1) + rng.normal(scale=20, size=(n, 1, 2))
    vel = rng.normal(size=(n, h, 2))
    fields = dict(
        x=np.concatenate((pos, vel), -1),
        x_mask=np.ones((n, h), bool),
        agent_ids=np.arange(n) + 10,
        target_mask=np.arange(n) == 0,
        y=rng.normal(size=(n, t, 2)),
        y_mask=np.ones((n, t), bool),
        scene_id="s",
        dataset="test",
    )
    fields.update(changes)
    return Scene(**fields)


def test_scene_to_data_fields_and_dtypes():
    scene = make_scene(n=4)
    data = scene_to_data(scene)
    assert data.num_nodes == 4
    assert data.x.shape == (4, 16, 4) and data.x.dtype == torch.float32
    assert data.x_mask.dtype == torch.bool and data.y.shape == (4, 25, 2) and data.y_mask.shape == (4, 25)
    assert torch.allclose(data.pos, torch.from_numpy(scene.x[:, -1, :2]).float())
    assert data.target_mask.tolist() == [True, False, False, False]
    assert data.agent_id.tolist() == [10, 11, 12, 13]
    assert data.origin.shape == (1, 2) and data.theta.shape == (1,)


def test_batches_scenes_of_different_sizes_without_custom_collate():
    datas = [scene_to_data(make_scene(n=n, seed=n)) for n in (1, 3, 7)]
    batch = Batch.from_data_list(datas)
    assert batch.num_graphs == 3 and batch.num_nodes == 11
    assert batch.x.shape == (11, 16, 4) and batch.y.shape == (11, 25, 2)
    assert batch.batch.tolist() == [0] + [1] * 3 + [2] * 7
    assert batch.origin.shape == (3, 2) and batch.theta.shape == (3,)
    assert batch.scene_id == ["s", "s", "s"]
    loaded = next(iter(DataLoader(datas, batch_size=3)))
    assert torch.equal(loaded.x, batch.x) and loaded.target_mask.sum() == 3


@pytest.mark.parametrize(
    "change, field",
    [
        (
            dict(
                x=np.zeros((0, 16, 4)),
                x_mask=np.zeros((0, 16), bool),
                agent_ids=np.zeros(0),
                target_mask=np.zeros(0, bool),
                y=np.zeros((0, 25, 2)),
                y_mask=np.zeros((0, 25), bool),
            ),
            "x",
        ),
        (dict(x=np.zeros((3, 16, 3))), "x"),
        (dict(x_mask=np.ones((3, 15), bool)), "x_mask"),
        (dict(x_mask=np.ones((3, 16))), "x_mask"),
        (dict(target_mask=np.zeros(3, bool)), "target_mask"),
        (dict(agent_ids=np.array([1, 1, 2])), "agent_ids"),
        (dict(y_mask=None), "y_mask"),
        (dict(dt=0.0), "dt"),
    ],
)
def test_invalid_scenes_name_the_field(change, field):
    with pytest.raises(SceneError, match=f"field '{field}'"):
        make_scene(**change)


def test_non_finite_values_are_reported_with_their_index():
    x = make_scene().x.copy()
    x[1, 4, 2] = np.nan
    with pytest.raises(SceneError, match=r"'x' holds 1 non-finite value\(s\), the first at index \(1, 4, 2\)"):
        make_scene(x=x)
    y = make_scene().y.copy()
    y[0, 3, 0] = np.inf
    with pytest.raises(SceneError, match="'y'"):
        make_scene(y=y)


def test_every_agent_must_be_observed_at_t0():
    mask = np.ones((3, 16), bool)
    mask[2, -1] = False
    with pytest.raises(SceneError, match=r"false at t0 for agent\(s\) \[12\]"):
        make_scene(x_mask=mask)


def test_single_agent_scene_is_valid():
    assert make_scene(n=1).num_agents == 1


@settings(max_examples=30, deadline=None)
@given(seed=st.integers(0, 10_000), agent=st.integers(0, 3))
def test_agent_frame_centres_rotates_and_inverts(seed, agent):
    scene = make_scene(n=4, seed=seed)
    local = scene.to_agent_frame(agent)
    # The agent sits at the origin at t0, heading along +x.
    assert np.allclose(local.x[agent, -1, :2], 0.0, atol=1e-9)
    first = local.x[agent, 0, :2]
    if np.linalg.norm(first) >= 1.0:
        assert abs(first[1]) < 1e-9 and first[0] < 0
    # Distances and speeds are preserved; the inverse recovers world coordinates.
    assert np.allclose(np.linalg.norm(local.x[..., 2:4], axis=-1), np.linalg.norm(scene.x[..., 2:4], axis=-1))
    assert np.allclose(local.to_world(local.y), scene.y)
    assert np.allclose(local.to_world(local.x[..., :2]), scene.x[..., :2])
    # Composing frames: moving again keeps the world coordinates.
    again = local.to_agent_frame((agent + 1) % 4)
    assert np.allclose(again.to_world(again.y), scene.y)


@settings(max_examples=30, deadline=None)
@given(seed=st.integers(0, 10_000), still=st.integers(0, 5))
def test_many_frames_at_once_equal_one_at_a_time(seed, still):
    """heading_at_t0 and move_to_frame over many agents at once give, bit for bit, their one-agent results."""
    scene = make_scene(n=6, seed=seed)
    x, mask = scene.x.copy(), scene.x_mask.copy()
    x[still, :, :2] = x[still, -1, :2]  # standing: the default heading
    mask[(still + 1) % 6, : seed % 16] = False
    default = 0.3
    heading = heading_at_t0(x[..., :2], mask, default)
    single = [heading_at_t0(x[i, :, :2], mask[i], default) for i in range(6)]
    assert heading[still] == default and heading.tolist() == single
    centre = x[:, -1, :2]
    many = move_to_frame({"p": (x[..., :2], "point")}, {"p": mask}, centre[:, None], heading[:, None])["p"]
    for i in range(6):
        one = move_to_frame({"p": (x[i, :, :2], "point")}, {"p": mask[i]}, centre[i], single[i])["p"]
        assert np.array_equal(many[i], one)


def test_agent_frame_keeps_masked_entries_zero():
    mask = np.ones((3, 16), bool)
    mask[1, :5] = False
    scene = make_scene(x_mask=mask, x=np.where(mask[..., None], make_scene().x, 0.0))
    local = scene.to_agent_frame(0)
    assert np.all(local.x[1, :5] == 0.0)


def test_standing_agent_uses_default_heading():
    x = make_scene().x.copy()
    x[0, :, :2] = 5.0
    local = make_scene(x=x).to_agent_frame(0, default_heading=np.pi / 2)
    assert local.theta == pytest.approx(np.pi / 2)


def test_agent_frame_transform_matches_scene_transform_and_inverts():
    scene = make_scene(n=5, seed=3)
    expected = scene_to_data(scene.to_agent_frame(2))
    moved = AgentFrame(agent=2)(scene_to_data(scene))
    for name in ("x", "pos", "y", "origin", "theta"):
        assert torch.allclose(moved[name], expected[name], atol=1e-4), name
    batch = Batch.from_data_list([moved, AgentFrame("target")(scene_to_data(scene))])
    world = to_world(batch.y, batch.origin[batch.batch], batch.theta[batch.batch])
    assert torch.allclose(world, torch.from_numpy(scene.y).float().repeat(2, 1, 1), atol=1e-4)
    assert repr(AgentFrame(agent=2)) == "AgentFrame(agent=2, default_heading=0.0)"
    assert repr(AgentFrame(agent=2, default_heading=1.0)) != repr(AgentFrame(agent=2))  # the repr keys a cache
