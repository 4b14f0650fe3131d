"""Batched simulated annealing (E_op) versus the per-agent reference, same schedule, same scenes.

    python benchmarks/smallworld_sa.py [--quick] [--out DIR] [--batch 64]

For N agents per scene: milliseconds per scene of the batched annealer (a batch of --batch scenes; on the
CPU its fused chains of swift_pyg.kernels, and for comparison its tensor loop, CUDA's path) and of the
reference (one agent and one proposal at a time, numpy), the speed-up, and the mean final cost of
both on the scenes the reference ran. Goal (issue 3), 64 scenes of 50 agents on this 2-core CPU:
batched <= 5 ms per scene, speed-up >= 50x, mean cost no worse than the reference's.
Writes smallworld_sa.json (a list of rows, one per N) and smallworld_sa.png.
"""

from __future__ import annotations

import time

import numpy as np
import torch

from swift_pyg import kernels
from swift_pyg.smallworld import AnnealSchedule, SmallWorldSpec, anneal, anneal_reference
from swift_pyg.smallworld.distance import characteristic_length
from swift_pyg.viz.backend import subplots

from _common import parser, table, write

SPEC = SmallWorldSpec()  # the default cost weights and exponent


def highway_scenes(n_scenes: int, n_agents: int, seed: int) -> torch.Tensor:
    """Agents on 4 lanes of 3.7 m, about 25 m apart along each lane, as dimensionless distances."""
    g = torch.Generator().manual_seed(seed)
    length = n_agents / 4 * 25.0
    along = torch.rand(n_scenes, n_agents, generator=g) * length
    lane = torch.randint(0, 4, (n_scenes, n_agents), generator=g) * 3.7
    pos = torch.stack((along, lane), -1)
    dist = torch.cdist(pos, pos, compute_mode="donot_use_mm_for_euclid_dist")
    valid = torch.ones(n_scenes, n_agents, dtype=torch.bool)
    return dist / characteristic_length(dist, valid)[:, None, None]


def main():
    p = parser(__doc__)
    p.add_argument("--batch", type=int, default=64, help="scenes per batched call")
    args = p.parse_args()
    torch.set_num_threads(2)
    available = kernels.available
    schedule = AnnealSchedule()
    sizes = (50,) if args.quick else (10, 25, 50, 100, 200)
    rows = []
    for n in sizes:
        dist = highway_scenes(args.batch, n, seed=n)
        anneal(
            dist[:2], None, SPEC.alpha, SPEC.beta, SPEC.varphi, AnnealSchedule(iterations=5)
        )  # warm-up (and the kernels' build)

        def best_ms(repeats: int) -> tuple[float, torch.Tensor]:
            times = []
            for _ in range(repeats):  # best of a few: this machine's timings vary by ~10 %
                start = time.perf_counter()
                _, cost = anneal(
                    dist, None, SPEC.alpha, SPEC.beta, SPEC.varphi, schedule, torch.Generator().manual_seed(0)
                )
                times.append((time.perf_counter() - start) * 1000 / args.batch)
            return min(times), cost

        batched_ms, cost = best_ms(1 if n >= 100 else 3)
        fused = kernels.available(dist)
        kernels.available = lambda tensor: False  # the tensor loop (CUDA's path), for comparison
        tensor_ms, tensor_cost = best_ms(1)
        kernels.available = available
        n_ref = 2 if args.quick else max(2, min(16, 1600 // n))
        start = time.perf_counter()
        ref_costs = [
            anneal_reference(
                dist[s].double().numpy(), SPEC.alpha, SPEC.beta, SPEC.varphi, schedule, np.random.default_rng(s)
            )[1]
            for s in range(n_ref)
        ]
        reference_ms = (time.perf_counter() - start) * 1000 / n_ref
        rows.append(
            {
                "n_agents": n,
                "batched_ms_per_scene": batched_ms,
                "reference_ms_per_scene": reference_ms,
                "speedup": reference_ms / batched_ms,
                "fused_cpu_kernel": fused,
                "tensor_loop_ms_per_scene": tensor_ms,
                "cost_tensor_loop": float(tensor_cost.double().mean()),
                "cost_batched": float(cost[:n_ref].double().mean()),
                "cost_reference": float(np.mean(ref_costs)),
                "cost_batched_all_scenes": float(cost.double().mean()),
                "reference_scenes": n_ref,
                "batch_scenes": args.batch,
            }
        )
    shown = [
        {
            "N": r["n_agents"],
            "batched ms/scene": f"{r['batched_ms_per_scene']:.2f}",
            "tensor loop ms/scene": f"{r['tensor_loop_ms_per_scene']:.2f}",
            "reference ms/scene": f"{r['reference_ms_per_scene']:.1f}",
            "speed-up": f"{r['speedup']:.0f}x",
            "mean J batched": f"{r['cost_batched']:.3f}",
            "mean J reference": f"{r['cost_reference']:.3f}",
            "ref scenes": r["reference_scenes"],
        }
        for r in rows
    ]
    print(
        f"schedule: T0 = {schedule.t0}, eta = {schedule.eta}, H = {schedule.iterations}; batches of {args.batch} "
        f"scenes; {torch.get_num_threads()} threads"
    )
    print(table(shown, list(shown[0])))
    path = write(__file__, args.out, {"schedule": vars(schedule), "rows": rows})
    if len(rows) > 1:
        fig, ax = subplots(figsize=(5, 3.5))
        ns = [r["n_agents"] for r in rows]
        ax.loglog(ns, [r["batched_ms_per_scene"] for r in rows], "o-", label="batched (fused CPU chains)")
        ax.loglog(ns, [r["tensor_loop_ms_per_scene"] for r in rows], "^-", label="batched (tensor loop)")
        ax.loglog(ns, [r["reference_ms_per_scene"] for r in rows], "s-", label="per-agent reference")
        ax.set(
            xlabel="agents per scene", ylabel="ms per scene", title=f"simulated annealing, H = {schedule.iterations}"
        )
        ax.legend()
        fig.tight_layout()
        fig.savefig(path.with_suffix(".png"), dpi=110)


if __name__ == "__main__":
    main()
