"""Batches of scenes holding only the fields a computation reads."""

from __future__ import annotations

from collections.abc import Iterable

from torch_geometric.data import Batch


def batch_of(data_list: list, fields: Iterable[str]) -> Batch:
    """``Batch.from_data_list(data_list)`` with only ``fields`` of the scenes (and ``batch``, ``ptr``): a
    pre-transform that reads a few fields of many scenes at once need not collate the others, which costs more
    than its own work."""
    keep = set(fields)
    return Batch.from_data_list(data_list, exclude_keys=[key for key in data_list[0].keys() if key not in keep])
