import subprocess
import sys
from pathlib import Path

import pytest
import torch
from torch_geometric.data import Batch, Data

from swift_pyg.nn import InteractionReasoning
from swift_pyg.nn.conv import (
    CoInfluencedConv,
    CoInfluencingConv,
    DirectInteractionConv,
    dense_adjacencies,
    dense_normalize,
)

LAYERS = {"direct": DirectInteractionConv, "co_influenced": CoInfluencedConv, "co_influencing": CoInfluencingConv}


def random_graph(n=9, p=0.3, seed=0, loops=True, isolated=(7,)):
    """A random directed weighted graph: A[i, j] = e_ij (i influenced by j), as edge_index j -> i."""
    g = torch.Generator().manual_seed(seed)
    a = (torch.rand(n, n, generator=g) < p).double() * torch.rand(n, n, generator=g, dtype=torch.float64).clamp(
        min=0.05
    )
    if not loops:
        a.fill_diagonal_(0)
    for v in isolated:
        a[v, :] = 0
        a[:, v] = 0
    i, j = a.nonzero(as_tuple=True)
    return a, torch.stack((j, i)), a[i, j]


def paper_matrices(a):
    """M_p, M_i, M_t straight from the paper's definitions, one entry at a time."""
    n = len(a)
    mp, mi, mt = (torch.zeros(n, n, dtype=torch.float64) for _ in range(3))
    for i in range(n):
        for j in range(n):
            mp[i, j] = 1 - (1 - a[i, j]) * (1 - a[j, i]) if i != j else a[i, i]
            for k in range(n):
                col, row = a[:, k].sum(), a[k, :].sum()
                if col > 0:
                    mi[i, j] += a[i, k] * a[j, k] / col
                if row > 0:
                    mt[i, j] += a[k, i] * a[k, j] / row
    return {"direct": mp, "co_influenced": mi, "co_influencing": mt}


def normalized(m):
    d = m.sum(1)
    inv = torch.where(d > 0, d.pow(-0.5), torch.zeros_like(d))
    return inv[:, None] * m * inv[None, :]


@pytest.mark.parametrize("name", LAYERS)
@pytest.mark.parametrize("seed", [0, 1, 2])
def test_sparse_equals_the_papers_equations(name, seed):
    a, edge_index, weight = random_graph(seed=seed)
    reference = paper_matrices(a)[name]
    assert torch.allclose(dense_adjacencies(a[None])[name][0], reference, atol=1e-12)
    layer = LAYERS[name](5, 4).double()
    index, value = layer.normalized_adjacency(edge_index, weight, len(a))
    sparse = torch.zeros_like(a)
    sparse[index[1], index[0]] = value
    assert torch.allclose(sparse, normalized(reference), atol=1e-12)
    assert torch.allclose(dense_normalize(reference[None])[0], normalized(reference), atol=1e-12)
    x = torch.randn(len(a), 5, dtype=torch.float64)
    expected = normalized(reference) @ (x @ layer.lin.weight.t()) + layer.bias
    assert torch.allclose(layer(x, edge_index, weight), expected, atol=1e-10)
    # Isolated node 7 receives nothing but the bias.
    assert torch.allclose(layer(x, edge_index, weight)[7], layer.bias)


@pytest.mark.parametrize("name", LAYERS)
def test_equivariant_under_node_permutation(name):
    a, edge_index, weight = random_graph(seed=3)
    layer = LAYERS[name](5, 4).double()
    x = torch.randn(len(a), 5, dtype=torch.float64)
    perm = torch.randperm(len(a), generator=torch.Generator().manual_seed(0))
    inverse = torch.empty_like(perm)
    inverse[perm] = torch.arange(len(a))
    out = layer(x, edge_index, weight)
    out_perm = layer(x[perm], inverse[edge_index], weight)
    assert torch.allclose(out_perm, out[perm], atol=1e-10)


@pytest.mark.parametrize("name", LAYERS)
def test_a_batch_equals_the_graphs_one_by_one(name):
    layer = LAYERS[name](5, 4).double()
    graphs = []
    for seed, n in enumerate((1, 6, 9)):
        a, edge_index, weight = random_graph(n=n, seed=seed, isolated=())
        graphs.append(Data(x=torch.randn(n, 5, dtype=torch.float64), edge_index=edge_index, edge_weight=weight))
    batch = Batch.from_data_list(graphs)
    out = layer(batch.x, batch.edge_index, batch.edge_weight)
    single = torch.cat([layer(g.x, g.edge_index, g.edge_weight) for g in graphs])
    assert torch.allclose(out, single, atol=1e-10)


@pytest.mark.parametrize("name", LAYERS)
def test_edge_weight_gradients(name):
    a, edge_index, weight = random_graph(n=6, p=0.45, seed=4, isolated=())
    layer = LAYERS[name](3, 2).double()
    x = torch.randn(6, 3, dtype=torch.float64)
    weight = weight.clone().requires_grad_(True)
    assert torch.autograd.gradcheck(lambda w: layer(x, edge_index, w), (weight,), eps=1e-6, atol=1e-5)


def test_self_loops_unweighted_edges_and_repr():
    edge_index = torch.tensor([[0, 1, 2, 2], [0, 0, 0, 1]])  # 0 <- 0 (loop), 0 <- 1, 0 <- 2, 1 <- 2
    x = torch.randn(4, 3)
    for kind in LAYERS.values():
        layer = kind(3, 2)
        out = layer(x, edge_index)
        assert out.shape == (4, 2) and torch.isfinite(out).all()
        assert torch.allclose(out[3], layer.bias)  # node 3 is isolated
        assert str(layer) == f"{kind.__name__}(3, 2)"
    # Direct: the loop stays a loop (weight e_00 = 1), both directions of 0 <- 1 become one entry each.
    index, value = DirectInteractionConv(3, 2).normalized_adjacency(edge_index, None, 4)
    assert sorted(map(tuple, index.t().tolist())) == [(0, 0), (0, 1), (0, 2), (1, 0), (1, 2), (2, 0), (2, 1)]


def test_cached_adjacency_is_reused():
    _, edge_index, weight = random_graph(seed=5)
    layer = CoInfluencedConv(5, 4, cached=True)
    x = torch.randn(9, 5)
    first = layer(x, edge_index, weight.float())
    assert torch.allclose(layer(x, edge_index[:, :2], None), first)  # the cache wins, like GCNConv(cached=True)
    layer.reset_parameters()
    assert layer._cached is None


def test_torch_compile_matches_eager():
    _, edge_index, weight = random_graph(seed=6)
    layer = CoInfluencingConv(5, 4)
    x = torch.randn(9, 5)
    compiled = torch.compile(layer)
    assert torch.allclose(compiled(x, edge_index, weight.float()), layer(x, edge_index, weight.float()), atol=1e-5)


def test_self_loops_enter_the_second_order_matrices_as_the_papers_sums_say():
    """With e_ii = 1 the sums over k include k = i and k = j: agent 0, influenced by agent 1 alone, is then
    co-influenced with it (k = 1: e_01 e_11 / (e_01 + e_11) = 1/2), and every agent keeps its own features."""
    a = torch.tensor([[1.0, 1.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]])  # e_01 = 1 and the three loops
    m = dense_adjacencies(a[None])
    assert m["co_influenced"][0, 0, 1] == 0.5 and m["co_influencing"][0, 0, 1] == 0.5
    assert (torch.diagonal(m["co_influenced"][0]) > 0).all() and (torch.diagonal(m["co_influencing"][0]) > 0).all()
    without = dense_adjacencies((a - torch.eye(3))[None])
    assert without["co_influenced"][0, 0, 1] == 0 and without["co_influenced"][0, 2, 2] == 0


@pytest.mark.parametrize("name", LAYERS)
@pytest.mark.parametrize("layout", ["coo", "csr"])
def test_a_sparse_adjacency_is_the_edge_index_it_holds(name, layout):
    """``Adj`` as PyG's layers take it: the transposed adjacency ``adj_t[i, j] = e_ij`` (the edge j -> i) as a
    torch.sparse tensor gives the output of its ``edge_index`` and weights; weights on both is an error."""
    a, edge_index, w = random_graph(seed=3)
    adj_t = a.to_sparse() if layout == "coo" else a.to_sparse_csr()
    torch.manual_seed(0)
    conv = LAYERS[name](5, 4).double()
    x = torch.randn(len(a), 5, dtype=torch.float64)
    torch.testing.assert_close(conv(x, adj_t), conv(x, edge_index, w))
    reasoning = InteractionReasoning(5, 8, 4, num_layers=2).double()
    torch.testing.assert_close(reasoning(x, adj_t), reasoning(x, edge_index, w))
    with pytest.raises(ValueError, match="sparse adjacency carries its weights"):
        conv(x, adj_t, w)


@pytest.mark.reliability("side effects", "handled")
def test_no_generated_propagate_file_is_left_in_the_temporary_folder():
    """PyG writes a generated ``propagate`` module per layer class to the temporary folder; a process that used
    the three layers leaves none of theirs behind."""
    code = (
        "import sys, torch\nfrom swift_pyg.nn import InteractionReasoning\n"
        "InteractionReasoning(4, 8, 4)(torch.randn(3, 4), torch.tensor([[0, 1], [1, 2]]))\n"
        "print(' '.join(m.__file__ for n, m in sys.modules.items() if n.endswith('_propagate')))"
    )
    result = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert result.returncode == 0, result.stderr[-2000:]
    files = result.stdout.split()
    assert len(files) == 3 and not any(Path(f).exists() for f in files)
