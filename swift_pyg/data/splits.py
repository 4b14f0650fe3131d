"""Deterministic train / val / test splits by target vehicle, so no vehicle is a target in two splits."""

from __future__ import annotations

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
