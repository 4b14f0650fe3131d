"""SWIFT speed and size on this CPU: parameters, forward / train-step time, inference latency, peak memory.

    python benchmarks/model.py [--quick] [--out DIR]

Scenes are synthetic highway scenes (4 lanes, 16 history and 25 future steps at 5 Hz) with E_op
precomputed, as in training with the SmallWorldGraph pre-transform. The script runs itself with larger
glibc malloc thresholds (_common.with_malloc_settings): measured here, a 32 x 30 train step took 1.57 s without them and
1.43 s with them, and the forward pass 509 ms and 406 ms (before the fused CPU scan). Inference runs under
torch.inference_mode, as swift-pyg predict does. Goals (issue 6):
train_step_s_32x30 <= 0.5 s and inference_ms_1x30 <= 20 ms. Writes model.json.
"""
from __future__ import annotations

import resource
import statistics
import time

from _common import parser, table, with_malloc_settings, write

with_malloc_settings()  # before anything allocates

import torch  # noqa: E402
from torch_geometric.data import Batch, Data  # noqa: E402

from swift_pyg.models import SWIFT, SWIFTConfig  # noqa: E402
from swift_pyg.smallworld import small_world_edges  # noqa: E402


def synthetic_scene(n: int, seed: int) -> Data:
    g = torch.Generator().manual_seed(seed)
    start = torch.stack((torch.rand(n, generator=g) * n / 4 * 25, torch.randint(0, 4, (n,), generator=g) * 3.7), -1)
    velocity = torch.stack((15 + 10 * torch.rand(n, generator=g), 0.3 * torch.randn(n, generator=g)), -1)
    t = torch.arange(-15, 26, dtype=torch.float) * 0.2
    track = start[:, None] + velocity[:, None] * t[None, :, None]
    x = torch.cat((track[:, :16], velocity[:, None].expand(n, 16, 2)), -1)
    data = Data(x=x, x_mask=torch.ones(n, 16, dtype=torch.bool), pos=track[:, 15], y=track[:, 16:],
                y_mask=torch.ones(n, 25, dtype=torch.bool), target_mask=torch.arange(n) == 0, dt=0.2)
    data.edge_index = small_world_edges(data, self_loops=False, generator=torch.Generator().manual_seed(seed))
    return data


def median_time(fn, repeats: int) -> float:
    fn()
    times = []
    for _ in range(repeats):
        start = time.perf_counter()
        fn()
        times.append(time.perf_counter() - start)
    return statistics.median(times)


def main():
    args = parser(__doc__).parse_args()
    torch.manual_seed(0)
    model = SWIFT(SWIFTConfig())
    optimizer = torch.optim.AdamW(model.parameters(), lr=1e-3, fused=True)  # as swift_pyg.train does
    n_params = sum(p.numel() for p in model.parameters())
    rows, result = [], {"n_params": n_params}
    for n in ((30,) if args.quick else (10, 30, 100)):
        batch = Batch.from_data_list([synthetic_scene(n, s) for s in range(32)])

        def forward():
            with torch.no_grad():
                model(batch)

        def train_step():
            loss = model.loss(batch, model(batch))["total"]
            optimizer.zero_grad()
            loss.backward()
            optimizer.step()

        repeats = 3 if n >= 100 else 11  # this shared 2-core machine's timings vary by +-25 % from run to run
        fwd, step = median_time(forward, repeats), median_time(train_step, repeats)
        rows.append({"scenes x agents": f"32 x {n}", "forward ms": f"{fwd * 1000:.0f}",
                     "train step s": f"{step:.3f}"})
        result[f"forward_ms_32x{n}"], result[f"train_step_s_32x{n}"] = fwd * 1000, step
        if n == 30:  # one thread: steadier here than two, for comparing versions
            threads = torch.get_num_threads()
            torch.set_num_threads(1)
            result["train_step_s_32x30_1thread"] = median_time(train_step, 5)
            torch.set_num_threads(threads)
    single = Batch.from_data_list([synthetic_scene(30, 99)])
    model.eval()

    def infer():
        with torch.inference_mode():
            model(single)
    result["inference_ms_1x30"] = median_time(infer, 20) * 1000
    result["peak_rss_mb"] = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
    print(f"SWIFT, {n_params:,} parameters, {torch.get_num_threads()} threads")
    print(table(rows, list(rows[0])))
    print(f"train step 32 x 30 on one thread: {result['train_step_s_32x30_1thread']:.3f} s")
    print(f"inference, one scene of 30 agents: {result['inference_ms_1x30']:.1f} ms (median of 20); "
          f"peak RSS {result['peak_rss_mb']:.0f} MB")
    print(f"goals: train_step_s_32x30 {result['train_step_s_32x30']:.3f} <= 0.5, "
          f"inference_ms_1x30 {result['inference_ms_1x30']:.1f} <= 20")
    write(__file__, args.out, result)


if __name__ == "__main__":
    main()
