"""E_op for one simulated scene and its small-world metrics, checked with networkx.

    python examples/small_world_graph.py

Simulates a minute of synchronized traffic, cuts it into scenes of 100 m road segments (the simulator's
window), anneals the optimized interaction graph E_op of the busiest scene (Algorithm 1 of the paper) and
compares its clustering, path length and the small-world coefficients with a radius graph and a
k-nearest-neighbour graph on the same agents.
"""

import torch

from swift_pyg.data import WindowConfig, regime_scenarios, scene_to_data, simulation_scenes
from swift_pyg.data.registry import SIMULATED_WINDOW
from swift_pyg.edges import knn_edges, radius_edges
from swift_pyg.sim import simulate
from swift_pyg.smallworld import small_world_edges
from swift_pyg.smallworld.metrics import graph_metrics

scenes, _, report = simulation_scenes(
    simulate(regime_scenarios(minutes=1.0)["synchronized"]), WindowConfig(**SIMULATED_WINDOW)
)
data = scene_to_data(max(scenes, key=lambda s: s.num_agents))
print(f"{report.summary()}\nbusiest scene: {data.num_nodes} agents")
graphs = {
    "E_op (annealed)": small_world_edges(data, self_loops=False, generator=torch.Generator().manual_seed(0)),
    "radius 15 m": radius_edges(data.pos, None, 15.0),
    "3-NN": knn_edges(data.pos, None, 3),
}
print(
    f"{'graph':>16} {'edges':>6} {'LCC':>4} {'C':>6} {'L':>6} {'sigma':>6} {'omega':>6}  (L, sigma, omega on the LCC)"
)
for name, edges in graphs.items():
    m = graph_metrics(edges, data.num_nodes, exact=True)
    print(
        f"{name:>16} {edges.size(1):>6} {m['lcc_nodes']:>4} {m['clustering']:>6.3f} {m['path_length']:>6.2f} "
        f"{m['sigma']:>6.2f} {m['omega']:>6.2f}"
    )
