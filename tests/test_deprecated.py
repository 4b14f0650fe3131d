"""Renamed and moved names keep a deprecated alias for one release."""

import importlib

import pytest

from swift_pyg import edges, losses, metrics
from swift_pyg.protocol import HIGHWAY, get_protocol


@pytest.mark.parametrize(
    "module, name, target",
    [
        ("swift_pyg.nn", "interaction_loss", losses.interaction_loss),
        ("swift_pyg.nn", "edge_f1", metrics.edge_f1),
        ("swift_pyg.smallworld", "to_edge_index", edges.to_edge_index),
        ("swift_pyg.smallworld", "split_edge_index", edges.split_edge_index),
        ("swift_pyg.smallworld", "edge_slots", edges.edge_slots),
        ("swift_pyg.smallworld.baselines", "radius_edges", edges.radius_edges),
        ("swift_pyg.smallworld.baselines", "knn_edges", edges.knn_edges),
        ("swift_pyg.smallworld.baselines", "complete_edges", edges.complete_edges),
    ],
)
def test_a_moved_name_warns_and_is_the_new_one(module, name, target):
    with pytest.warns(DeprecationWarning, match=f"moved to {target.__module__}.{name}"):
        assert getattr(importlib.import_module(module), name) is target
    with pytest.raises(AttributeError):
        _ = importlib.import_module(module).no_such_name


def test_the_old_protocol_name():
    with pytest.warns(DeprecationWarning, match="'ngsim' is now called 'highway'"):
        assert get_protocol("ngsim") is HIGHWAY
