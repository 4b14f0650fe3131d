"""NoisyHistory: the history corrupted as a noisy sensor would, the future clean; a dataset seen through it."""

import numpy as np
import pytest
import torch
from torch_geometric.data import InMemoryDataset
from torch_geometric.transforms import Compose

from swift_pyg.data import NoisyHistory, scene_to_data, to_world
from swift_pyg.data.transforms import with_noisy_history

from .test_scene import make_scene


def scene(n=6, seed=0, scene_id="s"):
    s = make_scene(n=n, seed=seed, scene_id=scene_id)
    return scene_to_data(s.to_agent_frame(0))  # in the frame of agent 0 at t0, as the loaders cut them


def world(data, points):
    return to_world(points, data.origin[0], data.theta[0])


def test_the_future_stays_where_it_was_and_the_history_moves_by_the_noise():
    clean = scene(n=200)
    noisy = NoisyHistory(rho=5, unit=0.1, seed=1)(clean)
    assert torch.allclose(world(noisy, noisy.y), world(clean, clean.y), atol=1e-4)  # the clean future
    shift = world(noisy, noisy.x[..., :2]) - world(clean, clean.x[..., :2])
    assert shift.std().item() == pytest.approx(0.5, rel=0.05)  # rho * unit per coordinate
    assert abs(shift.mean().item()) < 0.02


def test_velocities_and_frame_come_from_the_corrupted_positions():
    noisy = NoisyHistory(rho=3)(scene())
    positions = noisy.x[..., :2].numpy()
    backward = (positions[:, 1:] - positions[:, :-1]) / float(noisy.dt)
    assert np.allclose(noisy.x[:, 1:, 2:4].numpy(), backward, atol=1e-4)
    assert torch.allclose(noisy.x[0, -1, :2], torch.zeros(2), atol=1e-5)  # the centre agent at the origin
    start = noisy.x[0, 0, :2]
    assert abs(float(torch.atan2(-start[1], -start[0]))) < 1e-4  # heading along +x
    assert torch.allclose(noisy.pos, noisy.x[:, -1, :2])


def test_noise_is_seeded_per_scene_and_zero_noise_changes_nothing():
    a, b = scene(scene_id="a"), scene(scene_id="b")
    noisy = NoisyHistory(rho=3, seed=0)
    assert torch.equal(noisy(a).x, noisy(a).x)
    assert not torch.equal(noisy(a).x, NoisyHistory(rho=3, seed=1)(a).x)
    assert not torch.allclose(noisy(a).x - a.x, noisy(b).x - b.x)  # another scene, other noise
    assert torch.equal(NoisyHistory(rho=0)(a).x, a.x)
    with pytest.raises(ValueError, match="rho must be >= 0"):
        NoisyHistory(rho=-1)


def test_a_dataset_seen_through_the_noise_after_its_own_transform():
    clean = [scene(scene_id="a"), scene(scene_id="b")]
    dataset = InMemoryDataset(transform=lambda data: data.clone())  # a transform of its own, kept first
    dataset.data, dataset.slices = dataset.collate(clean)
    assert with_noisy_history(dataset, 0.0).transform is dataset.transform  # rho = 0: unchanged
    noisy = with_noisy_history(dataset, 3.0, seed=2)
    assert isinstance(noisy.transform, Compose) and noisy.transform.transforms[1].seed == 2
    assert torch.equal(noisy[1].x, NoisyHistory(rho=3.0, seed=2)(clean[1]).x)
