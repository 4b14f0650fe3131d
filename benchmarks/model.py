"""SWIFT speed and size on this CPU: parameters, forward, forward + backward and train-step time, the size of
the learned graph, inference latency, peak memory.

    python benchmarks/model.py [--quick] [--out DIR]

Scenes are synthetic highway scenes (4 lanes, 16 history and 25 future steps at 5 Hz) with E_op
precomputed, as in training with the SmallWorldGraph pre-transform. The script runs itself with larger
glibc malloc thresholds (_common.with_malloc_settings): measured here, a 32 x 30 train step took 1.57 s
without them and 1.43 s with them, and the forward pass 509 ms and 406 ms (before the fused CPU scan).
Inference runs under torch.inference_mode, as swift-pyg predict does. A one-thread matrix product
(machine_probe_ms) is timed before and after, as a yardstick of how busy the host is; it runs on one thread and
cannot see the host taking the second vCPU, which the two-thread speed-up of the 32 x 30 step shows
(thread_speedup_32x30). Both decide host_contended (see QUIET_PROBE_MS). On this shared machine, 14 runs over two
hours (the versions of one session) took 0.33-0.46 s per 32 x 30 step, classed quiet or contended alike, and
10.7-17.0 ms per inference (an earlier version: up to 0.72 s when the host was busiest). Goals (issue 6):
train_step_s_32x30 <= 0.5 s and inference_ms_1x30 <= 20 ms. Writes model.json.
"""

from __future__ import annotations

import resource
import statistics
import time

from _common import call_spans, parser, synthetic_scene, table, threads, with_malloc_settings, write

with_malloc_settings()  # before anything allocates

import torch  # noqa: E402
from torch_geometric.data import Batch  # noqa: E402

from swift_pyg.models import SWIFT, SWIFTConfig  # noqa: E402


def median_time(fn, repeats: int) -> float:
    """Median seconds of ``fn()`` over ``repeats`` calls after one warm-up call."""
    return statistics.median(end - start for start, end in call_spans(fn, repeats))


#: Bounds of a quiet host (host_contended is False within them): the one-thread probe at most 20 % above its
#: usual 0.9-1.0 ms, and two threads at least 1.3 x faster than one on the 32 x 30 step (1.5-1.8 measured
#: when both vCPUs are free; about 1 when the host has taken one of them).
QUIET_PROBE_MS, QUIET_SPEEDUP = 1.2, 1.3


def machine_probe_ms() -> float:
    """Median ms of one 15360 x 64 x 64 float32 matrix product on one thread (the size of a Mamba
    projection at 32 x 30): a yardstick for how busy the host is, read beside the timings (0.9-1.0 ms on
    this machine when it is quiet)."""
    g = torch.Generator().manual_seed(0)  # leaves the global seed, hence the model's initialisation, alone
    a, b = torch.randn(15360, 64, generator=g), torch.randn(64, 64, generator=g)
    with threads(1):
        return median_time(lambda: a @ b, 101) * 1000


def main():
    args = parser(__doc__).parse_args()
    torch.manual_seed(0)
    probe_before = machine_probe_ms()
    model = SWIFT(SWIFTConfig())
    # Fused AdamW as swift_pyg.train uses, with lr 0: each step computes the whole update, but the parameters
    # stay put, so that every timed step does the same work. With a learning rate the learned graph E_le
    # swings with the parameters on these random scenes (measured: ~4 edges per agent at initialisation,
    # none after one step, back to 2.4 per agent after a few more), and with it the cost of interaction
    # reasoning (up to +15 % for a nearly complete graph). The initialisation of seed 0 learns 4.1 edges per
    # agent at 32 x 30, a little denser than E_op (2.2 per agent).
    optimizer = torch.optim.AdamW(model.parameters(), lr=0.0, fused=True)
    n_params = sum(p.numel() for p in model.parameters())
    rows, result = [], {"n_params": n_params}
    for n in (30,) if args.quick else (10, 30, 100):
        batch = Batch.from_data_list([synthetic_scene(n, s) for s in range(32)])

        def forward():
            with torch.no_grad():
                model(batch)

        backward_done = []  # when each step's backward pass ended: forward + backward is timed within the step

        def train_step():
            optimizer.zero_grad()
            model.loss(batch, model(batch, agents=batch.target_mask))["total"].backward()  # as training decodes
            backward_done.append(time.perf_counter())
            optimizer.step()

        repeats = 5 if n >= 100 else 11  # this shared 2-core machine's timings vary by +-25 % from run to run
        fwd = median_time(forward, repeats)
        spans = call_spans(train_step, repeats)
        step = statistics.median(end - start for start, end in spans)
        fastest = min(end - start for start, end in spans)
        both = statistics.median(done - start for (start, _), done in zip(spans, backward_done[-repeats:]))
        with torch.no_grad():
            edges = model(batch).edge_index.size(1)
        rows.append(
            {
                "scenes x agents": f"32 x {n}",
                "E_le edges": edges,
                "forward ms": f"{fwd * 1000:.0f}",
                "forward + backward ms": f"{both * 1000:.0f}",
                "train step s": f"{step:.3f}",
                "fastest step s": f"{fastest:.3f}",
            }
        )
        result.update(
            {
                f"forward_ms_32x{n}": fwd * 1000,
                f"forward_backward_ms_32x{n}": both * 1000,
                f"train_step_s_32x{n}": step,
                f"train_step_min_s_32x{n}": fastest,
                f"learned_edges_32x{n}": edges,
            }
        )
        if n == 30:  # one thread: steadier here than two, for comparing versions
            with threads(1):
                result["train_step_s_32x30_1thread"] = median_time(train_step, 5)
    single = Batch.from_data_list([synthetic_scene(30, 99)])
    model.eval()

    def infer():
        with torch.inference_mode():
            model(single)

    if "train_step_min_s_32x100" in result:  # issue 17's scaling goal, on the fastest of each size's steps
        ratio = result["train_step_min_s_32x100"] / result["train_step_min_s_32x30"]
        result["step_ratio_100_to_30"], result["per_agent_ratio_100_to_30"] = ratio, ratio * 30 / 100
        print(f"scaling: the 32 x 100 step takes {ratio:.2f} x the 32 x 30 step ({ratio * 0.3:.2f} x per agent; "
              f"goal <= 3.8 x, 1.15 x per agent)")  # fmt: skip
    result["inference_ms_1x30"] = median_time(infer, 20) * 1000
    result["peak_rss_mb"] = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
    result["probe_ms_before"], result["probe_ms_after"] = probe_before, machine_probe_ms()
    print(f"SWIFT, {n_params:,} parameters, {torch.get_num_threads()} threads")
    print(table(rows, list(rows[0])))
    result["thread_speedup_32x30"] = speedup = result["train_step_s_32x30_1thread"] / result["train_step_s_32x30"]
    probes = (probe_before, result["probe_ms_after"])
    result["host_contended"] = contended = max(probes) > QUIET_PROBE_MS or speedup < QUIET_SPEEDUP
    print(
        f"train step 32 x 30 on one thread: {result['train_step_s_32x30_1thread']:.3f} s, two-thread speed-up "
        f"{speedup:.2f}"
    )
    print(
        f"inference, one scene of 30 agents: {result['inference_ms_1x30']:.1f} ms (median of 20); "
        f"peak RSS {result['peak_rss_mb']:.0f} MB"
    )
    print(
        f"machine probe (machine_probe_ms, 0.9-1.0 ms when the host is quiet): {probes[0]:.2f} ms before, "
        f"{probes[1]:.2f} ms after"
    )
    print(
        f"host {'CONTENDED: these timings do not represent this machine, run again' if contended else 'quiet'} "
        f"(quiet: probes <= {QUIET_PROBE_MS} ms and two-thread speed-up >= {QUIET_SPEEDUP})"
    )
    print(
        f"goals: train_step_s_32x30 {result['train_step_s_32x30']:.3f} <= 0.5, "
        f"inference_ms_1x30 {result['inference_ms_1x30']:.1f} <= 20"
    )
    write(__file__, args.out, result)


if __name__ == "__main__":
    main()
