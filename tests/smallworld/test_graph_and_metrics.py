import math

import networkx as nx
import numpy as np
import pytest
import torch
from torch_geometric.data import Batch

from swift_pyg.data import NGSIM, scene_to_data, write_ngsim_raw
from swift_pyg.edges import complete_edges, knn_edges, radius_edges
from swift_pyg.smallworld import AnnealSchedule, SmallWorldGraph, small_world_edges
from swift_pyg.smallworld.metrics import analytic_references, batch_graph_metrics, graph_metrics, to_networkx
from swift_pyg.smallworld.report import graph_report

from ..conftest import convoy_columns
from ..data.test_scene import make_scene


def undirected_edge_index(graph):
    e = torch.tensor(list(graph.edges()), dtype=torch.long).t()
    return torch.cat((e, e.flip(0)), 1)


def test_metrics_agree_with_networkx():
    g = nx.watts_strogatz_graph(40, 6, 0.1, seed=1)
    m = graph_metrics(undirected_edge_index(g), 40)
    assert m["clustering"] == pytest.approx(nx.average_clustering(g))
    assert m["path_length"] == pytest.approx(nx.average_shortest_path_length(g))
    assert m["lcc_share"] == 1.0 and m["degree_mean"] == pytest.approx(6.0)
    ref = analytic_references(40, 6.0)
    assert m["sigma"] == pytest.approx((m["clustering"] / ref["c_rand"]) / (m["path_length"] / ref["l_rand"]))
    assert m["sigma"] > 1.5  # a Watts-Strogatz graph is small-world


def test_directed_and_undirected_views_of_a_directed_graph():
    # 0 <- 1 <- 2 <- 3 (a chain of influence) plus an isolated node 4 and a self-loop.
    edges = torch.tensor([[1, 2, 3, 4], [0, 1, 2, 4]])
    m = graph_metrics(edges, 5)
    assert m["edges"] == 3 and m["in_degree_max"] == 1
    assert m["lcc_share"] == pytest.approx(4 / 5) and m["path_length"] == pytest.approx(
        nx.average_shortest_path_length(nx.path_graph(4))
    )
    assert m["directed_scc_share"] == pytest.approx(1 / 5) and math.isnan(m["directed_path_length"])
    assert m["sigma"] == 0.0 and math.isnan(m["omega"])  # the chain has no clustering; omega needs k > 2
    assert to_networkx(edges, 5).has_edge(1, 0)


def test_analytic_random_references_match_sampled_random_graphs():
    n, k = 50, 6
    samples = [nx.gnm_random_graph(n, n * k // 2, seed=s) for s in range(40)]
    samples = [g for g in samples if nx.is_connected(g)]
    ref = analytic_references(n, k)
    assert np.mean([nx.average_shortest_path_length(g) for g in samples]) == pytest.approx(ref["l_rand"], rel=0.05)
    assert np.mean([nx.average_clustering(g) for g in samples]) == pytest.approx(ref["c_rand"], rel=0.15)
    assert analytic_references(10, 9)["l_rand"] == pytest.approx(1.0)  # complete: dense-graph branch


def test_exact_sigma_and_omega_via_networkx():
    g = nx.connected_watts_strogatz_graph(16, 4, 0.2, seed=3)
    m = graph_metrics(undirected_edge_index(g), 16, exact=True, seed=0)
    assert np.isfinite(m["sigma"]) and np.isfinite(m["omega"]) and -1 <= m["omega"] <= 1


def test_batch_metrics_equal_graph_by_graph():
    graphs = [nx.path_graph(5), nx.complete_graph(4), nx.cycle_graph(6)]
    datas = [torch.zeros(len(g)) for g in graphs]
    offsets = np.cumsum([0] + [len(g) for g in graphs])
    edge_index = torch.cat([undirected_edge_index(g) + int(o) for g, o in zip(graphs, offsets, strict=False)], 1)
    batch = torch.cat([torch.full((len(d),), i) for i, d in enumerate(datas)])
    rows = batch_graph_metrics(edge_index[:, torch.randperm(edge_index.size(1))], batch)
    for g, row in zip(graphs, rows, strict=True):
        assert row == pytest.approx(graph_metrics(undirected_edge_index(g), len(g)), nan_ok=True)


def brute_force(pos, batch, keep):
    edges = []
    for i in range(len(pos)):
        for j in range(len(pos)):
            if i != j and batch[i] == batch[j] and keep(i, j):
                edges.append((j, i))
    return sorted(edges)


def test_baseline_graphs_against_brute_force():
    g = torch.Generator().manual_seed(0)
    pos = torch.rand(17, 2, generator=g) * 40
    batch = torch.tensor([0] * 5 + [1] * 2 + [2] * 10)
    dist = torch.cdist(pos, pos)
    as_list = lambda e: sorted(map(tuple, e.t().tolist()))  # noqa: E731
    assert as_list(radius_edges(pos, batch, 12.0)) == brute_force(pos, batch, lambda i, j: dist[i, j] <= 12.0)
    assert as_list(complete_edges(pos, batch)) == brute_force(pos, batch, lambda i, j: True)
    knn = as_list(knn_edges(pos, batch, 3))

    def nearest(i, j):
        same = [w for w in range(17) if batch[w] == batch[i] and w != i]
        return j in sorted(same, key=lambda w: float(dist[i, w]))[:3]

    assert knn == brute_force(pos, batch, nearest)


def test_small_world_edges_stay_inside_scenes_and_follow_the_convention():
    batch = Batch.from_data_list([scene_to_data(make_scene(n=n, seed=n)) for n in (1, 6, 9)])
    edges = small_world_edges(batch, generator=torch.Generator().manual_seed(0))
    assert (batch.batch[edges[0]] == batch.batch[edges[1]]).all()
    loops = edges[0] == edges[1]
    assert loops.sum() == batch.num_nodes  # e_ii = 1 for every agent
    without = small_world_edges(batch, self_loops=False, generator=torch.Generator().manual_seed(0))
    assert torch.equal(without, edges[:, ~loops])


def test_transform_inside_a_pyg_dataset_is_cached_and_deterministic(tmp_path):
    (tmp_path / "raw").mkdir()
    write_ngsim_raw(tmp_path / "raw" / "convoy.txt", convoy_columns(n_vehicles=30, frames=160, spacing=5.0))
    transform = SmallWorldGraph(seed=1)
    ds = NGSIM(str(tmp_path), "train", pre_transform=transform, log=False)
    assert all(
        d.edge_index.max() < d.num_nodes and (d.edge_index[0] == d.edge_index[1]).sum() == d.num_nodes for d in ds
    )
    again = NGSIM(str(tmp_path), "train", pre_transform=transform, force_reload=True, log=False)
    assert all(torch.equal(a.edge_index, b.edge_index) for a, b in zip(ds, again, strict=True))
    # Scene by scene (its own seed) the transform gives valid edges of the same kind.
    single = transform(ds[0].clone())
    assert single.edge_index.size(0) == 2 and (single.edge_index[0] == single.edge_index[1]).sum() == single.num_nodes
    assert "SmallWorldSpec(alpha=0.5" in repr(transform) and "iterations=300" in repr(transform)
    # Every field of the spec, the annealing schedule included, is part of the cache key.
    shorter = SmallWorldGraph(schedule=AnnealSchedule(iterations=10), seed=1)
    assert NGSIM(str(tmp_path), "train", pre_transform=shorter, log=False).processed_dir != ds.processed_dir


def test_per_regime_weights_follow_the_scene_regime():
    datas = [scene_to_data(make_scene(n=12, seed=s)) for s in range(3)]
    for regime, data in enumerate(datas):
        data.regime = torch.tensor([regime])
    table = ((0.2, 0.9), (0.5, 0.5), (0.9, 0.3))
    transform = SmallWorldGraph(per_regime=True, regime_table=table, self_loops=False, seed=3)
    batched = transform.apply_batched([d.clone() for d in datas])
    for regime, (data, got) in enumerate(zip(datas, batched, strict=True)):
        alpha, beta = table[regime]
        expected = small_world_edges(
            data, alpha=alpha, beta=beta, self_loops=False, generator=torch.Generator().manual_seed(3)
        )
        assert transform(data.clone()).edge_index.equal(expected)
        assert got.edge_index.size(0) == 2
    with pytest.raises(ValueError, match="FlowRegimeLabel"):
        transform(scene_to_data(make_scene(n=4, seed=0)))
    assert "per_regime=True" in repr(transform)


def test_graph_report_tables_per_group():
    datas = [scene_to_data(make_scene(n=n, seed=n)) for n in (1, 3, 5, 8, 12, 15, 20, 25)]
    report = graph_report(datas, title="unit", batch_size=3, progress=False)
    overall = report.result["groups"]["overall"]
    assert set(overall) == {"E_op", "radius 15 m", "3-NN", "complete"}
    assert overall["complete"]["clustering_mean"] == pytest.approx(
        np.mean([1.0 if n >= 3 else 0.0 for n in (1, 3, 5, 8, 12, 15, 20, 25)])
    )
    assert any(name.startswith("density") for name in report.result["groups"])
    assert len(report.metrics["E_op"]) == 8 and "| overall | E_op |" in report.table


def test_the_default_regime_table_is_neutral_and_a_table_comes_from_a_file(tmp_path):
    """Issue 17.4: E_op's weights are not the paper's grid-search results; a table is read from the file the
    package's grid search writes, its values (not its path) in the spec and the cache key."""
    from swift_pyg.smallworld import NEUTRAL_REGIME_TABLE, PAPER_REGIME_TABLE, SmallWorldSpec, write_regime_table

    spec = SmallWorldSpec()
    assert spec.regime_table == NEUTRAL_REGIME_TABLE != PAPER_REGIME_TABLE and (spec.alpha, spec.beta) == (0.5, 0.5)
    path = write_regime_table(tmp_path / "table.json", [(0.3, 0.7), (0.6, 0.6), (0.8, 0.4)], source="unit test")
    from_file = SmallWorldSpec(per_regime=True, regime_table=str(path))
    assert from_file.regime_table == ((0.3, 0.7), (0.6, 0.6), (0.8, 0.4)) and "0.8, 0.4" in repr(from_file)
    assert SmallWorldSpec.from_dict(from_file.to_dict()) == from_file
    (tmp_path / "bad.json").write_text("{}")
    with pytest.raises(ValueError, match="bad.json: not a regime table file"):
        SmallWorldSpec(regime_table=str(tmp_path / "bad.json"))
    # a table by name: its values, the same spec as the values given
    assert SmallWorldSpec(regime_table="paper") == SmallWorldSpec(regime_table=PAPER_REGIME_TABLE)
    assert SmallWorldSpec(regime_table="paper").to_dict()["regime_table"] == [list(r) for r in PAPER_REGIME_TABLE]
