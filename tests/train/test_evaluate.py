import math

import pytest
import torch
from torch_geometric.data import Batch, Data

from swift_pyg.config import dataset_from_config
from swift_pyg.models import Prediction
from swift_pyg.train import evaluate
from swift_pyg.train.evaluate import GRAPH_FIELDS, graph_counts, graph_result
from swift_pyg.train.fit import build_module

from ..conftest import tiny_config


def scenes(*edge_lists) -> Batch:
    """One scene per edge list (``(j, i)`` pairs), three agents each, E_op those edges."""
    data = [
        Data(
            edge_index=torch.tensor(edges).t().reshape(2, -1), target_mask=torch.ones(3, dtype=torch.bool), num_nodes=3
        )
        for edges in edge_lists
    ]
    return Batch.from_data_list(data)


def output(batch: Batch, edge_index, gamma=0.5):
    """A SWIFT-like output: the interaction graph ``edge_index`` (global node indices) with self-loops."""
    loops = torch.arange(batch.num_nodes).repeat(2, 1)
    params = torch.tensor([[0.2, 0.3, gamma]]).repeat(batch.num_graphs, 1)
    edges = torch.tensor(edge_index, dtype=torch.long).t().reshape(2, -1)
    trajectory = torch.zeros(batch.num_nodes, 1, 1, 2)
    return Prediction(
        trajectory, None, torch.ones(batch.num_nodes, 1), params=params, edge_index=torch.cat((edges, loops), 1)
    )


def test_a_graph_equal_to_e_op_scores_one_and_an_empty_one_zero():
    batch = scenes([(0, 1), (1, 2)], [(2, 0)])
    same = graph_result(graph_counts(output(batch, [(0, 1), (1, 2), (5, 3)]), batch))
    assert same["precision"] == same["recall"] == 1.0
    assert same["edges_per_agent"] == same["e_op_edges_per_agent"] == 3 / 6
    empty = graph_result(graph_counts(output(batch, []), batch))
    assert empty["edges_per_agent"] == 0 and empty["recall"] == 0 and math.isnan(empty["precision"])
    assert (empty["alpha"], empty["beta"], empty["gamma"]) == pytest.approx((0.2, 0.3, 0.5))


def test_counts_are_per_scene_and_half_right_is_half():
    batch = scenes([(0, 1), (1, 2)], [(2, 0)])
    # scene 0: one of its two E_op edges and a wrong one; scene 1 (nodes 3..5): nothing
    counts = graph_counts(output(batch, [(0, 1), (2, 1)]), batch)
    assert counts[:, :4].tolist() == [[3, 2, 2, 1], [3, 0, 1, 0]]
    r = graph_result(counts)
    assert r["precision"] == 0.5 and r["recall"] == 1 / 3 and set(r) == set(GRAPH_FIELDS)


def test_models_without_a_graph_have_no_counts():
    batch = scenes([(0, 1)])
    assert graph_counts(Prediction(torch.zeros(3, 1, 1, 2), None, torch.ones(3, 1)), batch) is None


def test_evaluate_reports_swifts_graph_overall_and_per_regime(sim_root):
    config = tiny_config(sim_root)
    model = build_module(config).model
    result = evaluate(model, dataset_from_config(config, "test", log=False))
    assert set(result["graph"]) == set(GRAPH_FIELDS)
    assert result["graph"]["e_op_edges_per_agent"] > 0 and 0 <= result["graph"]["recall"] <= 1
    assert all(set(r["graph"]) == set(GRAPH_FIELDS) for r in result["per_regime"].values())
    lstm = build_module(tiny_config(sim_root, "lstm")).model
    assert "graph" not in evaluate(lstm, dataset_from_config(config, "test", log=False))


def test_departures_from_a_reference_model(sim_root):
    config = tiny_config(sim_root, "lstm")
    data = dataset_from_config(config, "test", log=False)
    lstm, still = build_module(config).model, build_module(tiny_config(sim_root, "constant_velocity")).model
    assert "departure" not in evaluate(lstm, data)
    own = evaluate(still, data, reference=still)["departure"]
    assert own["predicted_std"] == 0.0 and own["real_std"] > 0 and math.isnan(own["correlation"])
    moved = evaluate(lstm, data, reference=still)["departure"]
    assert moved["predicted_std"] > 0 and moved["real_std"] == pytest.approx(own["real_std"])
    assert -1 <= moved["correlation"] <= 1
