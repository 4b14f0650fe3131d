"""The predictability measures on scenes whose futures are known: constant velocity exactly, and a departure that
only a neighbour's state tells."""

import numpy as np
import pytest
import torch

from swift_pyg.data import Scene, scene_to_data
from swift_pyg.models.prediction import FEATURE_SCALE
from swift_pyg.protocol import HIGHWAY
from swift_pyg.workflows.predictability import predictability, target_arrays

H, T, DT = HIGHWAY.hist_steps, HIGHWAY.fut_steps, HIGHWAY.dt


def convoy(rng, brake: bool) -> Scene:
    """Three cars in a lane, the first two scored; the middle one brakes (0.5 m/s^2) when the car ahead of it
    stands, which only that neighbour's speed at t0 tells."""
    speed = rng.uniform(8.0, 20.0, 3)
    if brake:
        speed[2] = 0.0
    start = np.array([0.0, 25.0, 50.0])
    t_hist, t_fut = np.arange(-H + 1, 1) * DT, np.arange(1, T + 1) * DT
    x = np.zeros((3, H, 4))
    x[..., 0] = start[:, None] + speed[:, None] * t_hist
    x[..., 2] = speed[:, None]
    y = np.zeros((3, T, 2))
    y[..., 0] = start[:, None] + speed[:, None] * t_fut
    if brake:
        y[1, :, 0] -= 0.25 * t_fut**2
    return Scene(x=x, x_mask=np.ones((3, H), bool), agent_ids=np.arange(3), target_mask=np.array([True, True, False]),
                 y=y, y_mask=np.ones((3, T), bool), dt=DT)  # fmt: skip


def splits(rng, n: int, brake_share: float) -> dict:
    return {split: [scene_to_data(convoy(rng, rng.random() < brake_share)) for _ in range(n)]
            for split in ("train", "val", "test")}  # fmt: skip


def test_target_arrays_take_every_scored_agent_and_its_neighbours():
    scenes = splits(np.random.default_rng(0), 4, 0.0)["train"]
    arrays = target_arrays(scenes, neighbours=3, batch_size=3)  # two batches
    assert arrays["y"].shape == (8, T, 2) and arrays["agents"].tolist() == [3.0] * 4
    near = arrays["with_neighbours"][:, H * 4 :].view(8, 3, 5) * FEATURE_SCALE  # the features are scaled
    assert near[:, :, 4].sum(1).tolist() == pytest.approx([2.0] * 8), "two neighbours seen each, the third padded"
    assert near[0, 0, 0].item() == pytest.approx(25.0, abs=1e-4)  # the first target's nearest: the car 25 m ahead


def test_constant_velocity_futures_have_no_departure():
    result = predictability(splits(np.random.default_rng(1), 20, 0.0), HIGHWAY, neighbours=2, epochs=1)
    assert max(result["rmse"]["constant_velocity"]) < 1e-3 and max(result["departure_std"]) < 1e-3
    assert result["test_targets"] == 40 and result["agents_per_scene"] == 3.0


def test_only_the_neighbours_tell_a_departure_that_depends_on_them_here_and_on_other_windows():
    """Fitted on convoys where a car brakes when its leader stands: on new convoys of the same kind (``transfer``)
    the neighbours' MLP keeps its accuracy and its departures follow the real ones; on convoys where nobody brakes
    CV is exact and the real departure has no spread."""
    torch.manual_seed(0)
    same, calm = splits(np.random.default_rng(3), 150, 0.5)["test"], splits(np.random.default_rng(4), 30, 0.0)["test"]
    result = predictability(splits(np.random.default_rng(2), 150, 0.5), HIGHWAY, neighbours=2, epochs=40,
                            transfer={"same": same, "calm": calm})  # fmt: skip
    cv, own, near = (result["rmse"][k][-1] for k in ("constant_velocity", "mlp_own", "mlp_with_neighbours"))
    assert result["departure_std"][-1] > 1.0  # half the middle cars brake 3 m short by 5 s
    assert near < 0.5 * own and own > 0.7 * cv, (cv, own, near)
    there = result["transfer"]["same"]
    near_there, own_there = there["rmse"]["mlp_with_neighbours"][-1], there["rmse"]["mlp_own"][-1]
    assert near_there < 0.5 * own_there and abs(near_there - near) < 0.25, (near_there, own_there, near)
    correlation = {name: d["correlation"] for name, d in there["departure"].items()}  # CV departs from nothing
    assert set(correlation) == {"mlp_own", "mlp_with_neighbours"} and correlation["mlp_with_neighbours"] > 0.9
    assert correlation["mlp_own"] < correlation["mlp_with_neighbours"]
    assert result["transfer"]["calm"]["test_targets"] == 60
    assert max(result["transfer"]["calm"]["rmse"]["constant_velocity"]) < 1e-3
    assert max(result["transfer"]["calm"]["departure_std"]) < 1e-3
