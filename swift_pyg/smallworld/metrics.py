r"""Small-world metrics of interaction graphs, computed with networkx.

For a directed interaction graph (edges j -> i, ``docs/data_contract.md``) this reports

* the **directed view**: average clustering (networkx's directed clustering, Fagiolo 2007) and the average
  shortest-path length on the largest strongly connected component;
* the **undirected view** (an edge wherever i -> j or j -> i), which is the one the small-world
  coefficients use, as in Watts & Strogatz: average clustering C, average shortest-path length L on the
  largest connected component (LCC, with its share of the nodes), mean degree k;
* degree statistics (in / out);
* :math:`\sigma = (C / C_r) / (L / L_r)` and :math:`\omega = L_r / L - C / C_\ell` on the LCC.

Self-loops are ignored. The fast path (default) uses analytic references, suited to thousands of small
graphs: :math:`C_r = k / (n - 1)`, :math:`L_r = (\ln n - \gamma) / \ln k + 1/2` (Fronczak et al. 2004,
within about 3 % of sampled random graphs of 50 nodes) and :math:`C_\ell = 3 (k - 2) / (4 (k - 1))` (ring
lattice). That :math:`L_r` is a sparse-graph asymptote and falls below 2 for the dense graphs of small
scenes (1.3 for a complete graph); there, random graphs have diameter 2 and
:math:`L_r = 1 \cdot p + 2 (1 - p) = 2 - p` with :math:`p = k / (n - 1)` is used instead;
they need :math:`k > 1`, and :math:`\omega` needs :math:`k > 2`. ``exact=True`` calls networkx's
``sigma`` / ``omega`` instead, which sample random and lattice graphs (minutes per graph).
Undefined values are ``nan``.
"""

from __future__ import annotations

import math

import networkx as nx
import numpy as np
import torch

from ..edges import split_edge_index

EULER_GAMMA = 0.5772156649015329
MIN_NODES = 4  # below this, C and L of a graph carry no small-world information


def to_networkx(edge_index, num_nodes: int, directed: bool = True):
    """A networkx (Di)Graph of ``edge_index`` (row 0 source, row 1 target), without self-loops."""
    graph = nx.DiGraph() if directed else nx.Graph()
    graph.add_nodes_from(range(num_nodes))
    edges = torch.as_tensor(edge_index).t().tolist()
    graph.add_edges_from((j, i) for j, i in edges if i != j)
    return graph


def _path_length(graph) -> tuple[float, float]:
    """Average shortest-path length on the largest (strongly) connected component, and its node share."""
    components = nx.strongly_connected_components(graph) if graph.is_directed() else nx.connected_components(graph)
    largest = max(components, key=len)
    share = len(largest) / graph.number_of_nodes()
    if len(largest) < 2:
        return math.nan, share
    return nx.average_shortest_path_length(graph.subgraph(largest)), share


def analytic_references(n: int, k: float) -> dict:
    """Clustering and path length of equivalent random and ring-lattice graphs (see the module docstring)."""
    c_rand = k / (n - 1) if n > 1 else math.nan
    l_rand = (math.log(n) - EULER_GAMMA) / math.log(k) + 0.5 if k > 1 and n > 1 else math.nan
    if l_rand < 2:  # dense: diameter 2
        l_rand = 2 - k / (n - 1)
    c_latt = 3 * (k - 2) / (4 * (k - 1)) if k > 2 else math.nan
    return {"c_rand": c_rand, "l_rand": l_rand, "c_latt": c_latt}


def graph_metrics(edge_index, num_nodes: int, exact: bool = False, seed: int = 0) -> dict:
    """Metrics of one interaction graph (see the module docstring); all floats, ``nan`` if undefined."""
    directed = to_networkx(edge_index, num_nodes, directed=True)
    undirected = directed.to_undirected()
    out_deg = np.array([d for _, d in directed.out_degree()], dtype=float)
    in_deg = np.array([d for _, d in directed.in_degree()], dtype=float)
    degree = np.array([d for _, d in undirected.degree()], dtype=float)
    result = {
        "nodes": num_nodes,
        "edges": directed.number_of_edges(),
        "undirected_edges": undirected.number_of_edges(),
        "in_degree_mean": float(in_deg.mean()),
        "in_degree_max": float(in_deg.max()),
        "out_degree_mean": float(out_deg.mean()),
        "out_degree_max": float(out_deg.max()),
        "degree_mean": float(degree.mean()),
        "degree_std": float(degree.std()),
    }
    result["directed_clustering"] = nx.average_clustering(directed) if num_nodes else math.nan
    result["directed_path_length"], result["directed_scc_share"] = _path_length(directed)
    result["clustering"] = nx.average_clustering(undirected) if num_nodes else math.nan
    result["path_length"], result["lcc_share"] = _path_length(undirected)
    largest = undirected.subgraph(max(nx.connected_components(undirected), key=len))
    n, k = largest.number_of_nodes(), 2 * largest.number_of_edges() / max(largest.number_of_nodes(), 1)
    c_lcc = nx.average_clustering(largest)
    l_lcc = result["path_length"]
    result.update(lcc_nodes=n, lcc_degree_mean=k, sigma=math.nan, omega=math.nan)
    if n < MIN_NODES:
        return result
    if exact:
        if k > 1 and largest.number_of_edges() >= 4:
            result["sigma"] = nx.sigma(largest, niter=20, nrand=5, seed=seed)
            result["omega"] = nx.omega(largest, niter=5, nrand=5, seed=seed)
        return result
    ref = analytic_references(n, k)
    result.update(ref)
    if k > 1 and l_lcc > 0 and ref["c_rand"] > 0:
        result["sigma"] = (c_lcc / ref["c_rand"]) / (l_lcc / ref["l_rand"])
    if k > 2:
        result["omega"] = ref["l_rand"] / l_lcc - c_lcc / ref["c_latt"]
    return result


def batch_graph_metrics(edge_index, batch, exact: bool = False) -> list[dict]:
    """:func:`graph_metrics` of every scene of a PyG batch (``batch`` assigns nodes to scenes)."""
    batch = torch.as_tensor(batch)
    counts = torch.bincount(batch).tolist()
    return [
        graph_metrics(edges, n, exact)
        for edges, n in zip(split_edge_index(edge_index, batch, len(counts)), counts, strict=True)
    ]
