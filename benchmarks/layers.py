"""Forward + backward time of the interaction layers and InteractionReasoning versus PyG's GCNConv.

    python benchmarks/layers.py [--quick] [--out DIR]

Same graphs for every layer: batches of 64 scenes of N agents on a 4-lane road, each agent influenced by
its k nearest agents (k = 4; the "edges" rows vary k at N = 50). Goal (issue 5): each adjacency layer
within 3x of GCNConv on the same edge set. Writes layers.json.
"""

from __future__ import annotations

import time

import torch
from torch_geometric.nn import GCNConv

from swift_pyg.edges import knn_edges
from swift_pyg.nn import CoInfluencedConv, CoInfluencingConv, DirectInteractionConv, InteractionReasoning

from _common import parser, table, write

CHANNELS = 64


def scenes(n_scenes: int, n_agents: int, seed: int = 0):
    g = torch.Generator().manual_seed(seed)
    along = torch.rand(n_scenes * n_agents, generator=g) * n_agents / 4 * 25
    lane = torch.randint(0, 4, (n_scenes * n_agents,), generator=g) * 3.7
    batch = torch.arange(n_scenes).repeat_interleave(n_agents)
    return torch.stack((along, lane), -1), batch


def time_it(fn, repeats: int) -> float:
    fn()
    start = time.perf_counter()
    for _ in range(repeats):
        fn()
    return (time.perf_counter() - start) / repeats * 1000


def measure(x, edge_index, repeats):
    layers = {
        "GCNConv": GCNConv(CHANNELS, CHANNELS),
        "DirectInteractionConv": DirectInteractionConv(CHANNELS, CHANNELS),
        "CoInfluencedConv": CoInfluencedConv(CHANNELS, CHANNELS),
        "CoInfluencingConv": CoInfluencingConv(CHANNELS, CHANNELS),
        "InteractionReasoning (2 layers)": InteractionReasoning(CHANNELS, CHANNELS, CHANNELS, num_layers=2),
    }

    def step(layer):
        def run():
            x.grad = None
            layer(x, edge_index).sum().backward()

        return run

    return {name: time_it(step(layer), repeats) for name, layer in layers.items()}


def main():
    args = parser(__doc__).parse_args()
    torch.set_num_threads(2)
    rows = []
    configs = [(50, 4)] if args.quick else [(10, 4), (50, 4), (200, 4), (50, 2), (50, 8), (50, 16)]
    for n, k in configs:
        pos, batch = scenes(64, n)
        edge_index = knn_edges(pos, batch, k)
        x = torch.randn(pos.size(0), CHANNELS, requires_grad=True)
        ms = measure(x, edge_index, repeats=5 if n >= 200 else 10)
        gcn = ms["GCNConv"]
        for name, value in ms.items():
            rows.append(
                {
                    "agents": n,
                    "k": k,
                    "edges": edge_index.size(1),
                    "layer": name,
                    "ms": value,
                    "ratio_to_gcn": value / gcn,
                }
            )
    shown = [
        {
            "N": r["agents"],
            "k": r["k"],
            "edges": r["edges"],
            "layer": r["layer"],
            "fwd+bwd ms": f"{r['ms']:.2f}",
            "x GCNConv": f"{r['ratio_to_gcn']:.2f}",
        }
        for r in rows
    ]
    print(f"batches of 64 scenes, {CHANNELS} channels, forward + backward, {torch.get_num_threads()} threads")
    print(table(shown, list(shown[0])))
    write(__file__, args.out, {"channels": CHANNELS, "rows": rows})


if __name__ == "__main__":
    main()
