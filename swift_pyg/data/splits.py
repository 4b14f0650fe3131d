"""Deterministic train / val / test splits by target vehicle, so no vehicle is a target in two splits."""

from __future__ import annotations

import dataclasses

import numpy as np

SPLITS = ("train", "val", "test")
#: The splits a dataset can be read as: its three, or ``all`` of its windows (for evaluating on another set).
ALL = "all"
READ_SPLITS = (*SPLITS, ALL)


def split_by_vehicle(keys: list[tuple], fractions=(0.7, 0.1, 0.2), seed: int = 0) -> dict[str, np.ndarray]:
    """Assign each window to a split by its target's key (e.g. ``(recording, vehicle_id)``).

    The distinct keys are sorted, shuffled by ``seed`` and cut by ``fractions``, so the result does not
    depend on the order the windows came in. Returns the window indices of each split.
    """
    if len(fractions) != len(SPLITS) or min(fractions) < 0 or abs(sum(fractions) - 1) > 1e-9:
        raise ValueError(f"fractions must be three non-negative numbers summing to 1, got {fractions}")
    names = np.array([f"{k!r}" for k in keys])
    distinct, inverse = np.unique(names, return_inverse=True)
    shuffled = np.random.default_rng(seed).permutation(len(distinct))
    cuts = np.round(np.cumsum(fractions)[:-1] * len(distinct)).astype(int)
    split_of_key = np.empty(len(distinct), dtype=np.int64)
    for i, part in enumerate(np.split(shuffled, cuts)):
        split_of_key[part] = i
    split_of_window = split_of_key[inverse]
    return {name: np.flatnonzero(split_of_window == i) for i, name in enumerate(SPLITS)}


def split_scored_agents(scenes: list, keys: list[list[tuple]], fractions=(0.7, 0.1, 0.2), seed: int = 0) -> dict:
    """Scenes that score several agents (``keys``: per scene, the key of each scored agent in the order of its
    ``target_mask``) split by those agents' vehicles as :func:`split_by_vehicle` splits targets: each split
    keeps the scenes scoring one of its vehicles, with ``target_mask`` narrowed to them (the others stay as
    context), so no vehicle is scored in two splits. Returns the scenes of each split."""
    flat = [key for scene_keys in keys for key in scene_keys]
    split_of = np.empty(len(flat), dtype=np.int64)
    for i, idx in enumerate(split_by_vehicle(flat, fractions, seed).values()):
        split_of[idx] = i
    bounds = np.cumsum([0] + [len(k) for k in keys])
    splits = {name: [] for name in SPLITS}
    for scene, a, b in zip(scenes, bounds[:-1], bounds[1:]):
        scored = np.flatnonzero(scene.target_mask)
        for i, name in enumerate(SPLITS):
            mine = scored[split_of[a:b] == i]
            if len(mine):
                splits[name].append(_scoring_only(scene, mine))
    return splits


def _scoring_only(scene, agents):
    """``scene`` with ``target_mask`` narrowed to ``agents`` (indices); the others stay as context."""
    mask = np.zeros_like(scene.target_mask)
    mask[agents] = True
    return dataclasses.replace(scene, target_mask=mask)


def keep_vehicles(scenes: list, fraction: float, seed: int = 0) -> tuple[list, dict]:
    """A seeded ``fraction`` of the scenes' scored vehicles (:meth:`~swift_pyg.data.Scene.vehicle_keys`): the
    distinct keys sorted, shuffled by ``seed`` and the first ``round(fraction * n)`` kept, so the subsets of one
    seed are nested (the 30 % one lies inside the 60 % one). Each scene keeps its other agents as context, its
    ``target_mask`` narrowed to the kept vehicles; scenes left without a scored agent are dropped. Returns the
    scenes and the counts of vehicles and scenes kept."""
    if not 0 < fraction <= 1:
        raise ValueError(f"the training fraction must lie in (0, 1], got {fraction}")
    keys = sorted({repr(k) for scene in scenes for k in scene.vehicle_keys()})
    order = np.random.default_rng(seed).permutation(len(keys))
    kept = {keys[i] for i in order[: int(round(fraction * len(keys)))]}
    out = []
    for scene in scenes:
        scored = np.flatnonzero(scene.target_mask)
        mine = [i for i, key in zip(scored, scene.vehicle_keys()) if repr(key) in kept]
        if mine:
            out.append(_scoring_only(scene, mine))
    counts = {"fraction": fraction, "vehicles": len(kept), "of_vehicles": len(keys), "scenes": len(out),
              "of_scenes": len(scenes)}  # fmt: skip
    return out, counts
