import numpy as np
import pytest
import torch
from hypothesis import given, settings
from hypothesis import strategies as st

from swift_pyg.data import split_by_vehicle


@settings(max_examples=40, deadline=None)
@given(st.lists(st.tuples(st.sampled_from("abc"), st.integers(0, 60)), min_size=1, max_size=300), st.integers(0, 99))
def test_no_vehicle_in_two_splits_and_order_independent(keys, seed):
    splits = split_by_vehicle(keys, seed=seed)
    assert sorted(np.concatenate(list(splits.values())).tolist()) == list(range(len(keys)))
    owners = {}
    for name, idx in splits.items():
        for i in idx:
            assert owners.setdefault(keys[i], name) == name
    perm = np.random.default_rng(seed).permutation(len(keys))
    shuffled = split_by_vehicle([keys[i] for i in perm], seed=seed)
    assert {n: sorted(perm[i] for i in idx) for n, idx in shuffled.items()} == {
        n: sorted(idx) for n, idx in splits.items()
    }


def test_fractions_are_by_vehicle_and_seeded():
    keys = [("rec", v) for v in range(100) for _ in range(3)]
    splits = split_by_vehicle(keys, seed=1)
    assert {n: len(i) // 3 for n, i in splits.items()} == {"train": 70, "val": 10, "test": 20}
    assert all(np.array_equal(a, b) for a, b in zip(splits.values(), split_by_vehicle(keys, seed=1).values()))
    assert not np.array_equal(splits["test"], split_by_vehicle(keys, seed=2)["test"])
    with pytest.raises(ValueError, match="fractions"):
        split_by_vehicle(keys, fractions=(0.5, 0.5, 0.5))


def test_scenes_scoring_several_agents_split_by_the_scored_vehicles(tmp_path):
    from swift_pyg.data import WindowConfig, cut_windows, read_ngsim, write_ngsim_raw
    from swift_pyg.data.splits import split_scored_agents

    from ..conftest import convoy_columns

    write_ngsim_raw(tmp_path / "c.txt", convoy_columns(n_vehicles=40, frames=160, spacing=4.0, lanes=3))
    tracks = read_ngsim(tmp_path / "c.txt")[0]
    per_target, target_keys, _ = cut_windows(tracks, WindowConfig(neighbour_range=30.0))
    scenes, keys, _ = cut_windows(tracks, WindowConfig(neighbour_range=30.0, scenes="per_segment"))
    by_target = split_by_vehicle(target_keys, seed=3)
    splits = split_scored_agents(scenes, keys, seed=3)
    for name, idx in by_target.items():  # the same vehicles scored in each split, at the same t0
        expected = sorted((target_keys[i][1], per_target[i].t0) for i in idx)
        got = sorted((int(v), s.t0) for s in splits[name] for v in s.agent_ids[s.target_mask])
        assert got == expected
    assert all(s.target_mask.any() for v in splits.values() for s in v)


def test_training_fractions_are_nested_by_vehicle(tmp_path):
    from swift_pyg.data import WindowConfig, cut_windows, read_ngsim, write_ngsim_raw
    from swift_pyg.data.splits import keep_vehicles

    from ..conftest import convoy_columns

    write_ngsim_raw(tmp_path / "c.txt", convoy_columns(n_vehicles=40, frames=160, spacing=4.0, lanes=3))
    tracks = read_ngsim(tmp_path / "c.txt")[0]
    for config in (WindowConfig(neighbour_range=30.0), WindowConfig(neighbour_range=30.0, scenes="per_segment")):
        scenes, _, _ = cut_windows(tracks, config)
        scored = {f: keep_vehicles(scenes, f, seed=2) for f in (0.3, 0.6, 1.0)}
        vehicles = {f: {k for s in kept for k in s.vehicle_keys()} for f, (kept, _) in scored.items()}
        assert vehicles[0.3] < vehicles[0.6] < vehicles[1.0]
        assert len(vehicles[0.6]) == round(0.6 * len(vehicles[1.0])) == scored[0.6][1]["vehicles"]
        every = {(k, s.t0) for s in scenes for k in s.vehicle_keys()}  # each kept vehicle keeps all its windows
        kept = {(k, s.t0) for s in scored[0.6][0] for k in s.vehicle_keys()}
        assert kept == {(k, t) for k, t in every if k in vehicles[0.6]}
        assert all(s.target_mask.any() for s in scored[0.3][0])
    with pytest.raises(ValueError, match="training fraction"):
        keep_vehicles(scenes, 0.0)


def test_a_training_fraction_leaves_validation_and_test_whole(tmp_path):
    from swift_pyg.data import SimulatedTraffic, WindowConfig, regime_scenarios

    scenarios = {"c": regime_scenarios(minutes=0.3)["congested"]}
    config = WindowConfig(stride_sec=2.0, neighbour_range=100.0, scenes="per_segment")

    def sets(fraction):
        return {
            split: SimulatedTraffic(str(tmp_path), split, scenarios, config=config, train_fraction=fraction, log=False)
            for split in ("train", "val", "test")
        }

    whole, part = sets(1.0), sets(0.5)
    for split in ("val", "test"):
        assert torch.equal(whole[split]._data.target_mask, part[split]._data.target_mask)
    assert 0.35 < int(part["train"]._data.target_mask.sum()) / int(whole["train"]._data.target_mask.sum()) < 0.65
    assert part["train"].report["train_fraction"]["fraction"] == 0.5 and "train_fraction" not in whole["train"].report
