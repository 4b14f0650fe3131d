"""The fused CPU kernels of swift_pyg.kernels against the PyTorch operations they replace.

    python benchmarks/kernels.py [--quick] [--out DIR]

At the shapes of a benchmarks/model.py batch (32 scenes x 30 agents):

* the selective scan of a Mamba block, and the block from in_proj to the gated scan (Mamba.gated_scan, fused
  as FusedMambaInner: convolution + SiLU, x_proj, dt_proj, scan) against PyTorch operations: 960 sequences of 16
  history steps, or 28 for the hybrid decoder's joint sequence; 64 channels, 8 states; gate, step-size bias
  and softplus as Mamba uses them;
* attention (AttentionBlock, 4 heads of 16 channels) against flash attention: the 6 mode queries of each of 960
  agents on 6 keys (the decoders' self-attention) and on 16 history keys (the hybrid cross-attention), and the 16
  history queries (static encoder) and 6 mode queries (dynamic encoder) of each of about 500 agents in 32 scenes on
  their scene's keys padded to 70 slots, with the scene's keys read in place or gathered per agent;
* the graph learner's pair layer for the 27 840 candidate pairs (128 channels, 6 pair features).

Forward (no autograd) and forward + backward, median and minimum of the repeats (this shared machine's
timings vary by +-25 %; the minimum is the steadier figure for comparing versions). Writes kernels.json.
"""

from __future__ import annotations

import os
import statistics
import sys

from _common import call_spans, parser, table, with_malloc_settings, write

with_malloc_settings()  # before anything allocates, as benchmarks/model.py

import torch  # noqa: E402

from swift_pyg import kernels  # noqa: E402
from swift_pyg.nn import Mamba  # noqa: E402
from swift_pyg.nn.attention import heads_attention  # noqa: E402
from swift_pyg.nn.fused import FusedAttention, FusedPairLayer, FusedScan  # noqa: E402
from swift_pyg.nn.graph_learner import torch_pair_layer  # noqa: E402
from swift_pyg.nn.mamba import torch_selective_scan  # noqa: E402

CHANNELS, STATES, HEADS = 64, 8, 4


def random(generator: torch.Generator, *shape, scale: float = 1.0) -> torch.Tensor:
    return (torch.randn(*shape, generator=generator) * scale).requires_grad_()


def scan_inputs(sequences: int, length: int, generator: torch.Generator) -> list:
    A = (-torch.arange(1, STATES + 1, dtype=torch.float).expand(CHANNELS, STATES)).contiguous().requires_grad_()
    u, delta, z = (random(generator, sequences, length, CHANNELS, scale=scale) for scale in (1.0, 0.5, 1.0))
    B, C = random(generator, sequences, length, STATES), random(generator, sequences, length, STATES)
    D, bias = torch.ones(CHANNELS).requires_grad_(), (torch.rand(CHANNELS, generator=generator) * -3).requires_grad_()
    return [u, delta, A, B, C, D, z, bias, torch.ones(sequences, length, dtype=torch.bool)]


def pair_layer_inputs(agents: int, pairs_per_agent: int, generator: torch.Generator) -> list:
    pairs = agents * pairs_per_agent
    i = torch.arange(agents).repeat_interleave(pairs_per_agent)
    j = torch.randint(0, agents, (pairs,), generator=generator)
    return [
        random(generator, agents, 2 * CHANNELS),
        random(generator, agents, 2 * CHANNELS),
        torch.randn(pairs, 6, generator=generator),
        random(generator, 2 * CHANNELS, 6),
        i,
        j,
        torch.rand(pairs, 2, generator=generator).requires_grad_(),
    ]


def without_kernels(fn):
    """``fn`` on PyTorch operations: run with :func:`swift_pyg.kernels.available` answering False."""

    def run(*inputs):
        available, kernels.available = kernels.available, lambda *_, **__: False
        try:
            return fn(*inputs)
        finally:
            kernels.available = available

    return run


def timings(fn, inputs: list, repeats: int) -> dict:
    """Forward and forward + backward milliseconds (median, min) of ``fn(*inputs)``."""
    grad = torch.ones(1)

    def forward():
        with torch.no_grad():
            fn(*inputs)

    def both():
        out = fn(*inputs)
        torch.autograd.backward(out, grad.expand_as(out))

    result = {}
    for name, step in (("forward", forward), ("forward+backward", both)):
        times = [(end - start) * 1000 for start, end in call_spans(step, repeats)]
        result[name] = (statistics.median(times), min(times))
    return result


def main():
    args = parser(__doc__).parse_args()
    if kernels.load() is None:
        sys.exit("the fused kernels could not be built here; nothing to compare")
    torch.manual_seed(0)
    block = Mamba(CHANNELS, d_state=STATES, expand=1)
    g = torch.Generator().manual_seed(0)
    cases = []  # (kernel, shape, inputs, fused, PyTorch) or (kernel, shape, inputs, {implementation: fn})
    for length in (16,) if args.quick else (16, 28):
        inputs = scan_inputs(960, length, torch.Generator().manual_seed(length))
        cases += [
            (
                "scan",
                f"960 x {length}",
                inputs,
                lambda *a: FusedScan.apply(*a[:8], a[8], True, False),
                lambda *a: torch_selective_scan(*a[:8], mask=a[8], delta_softplus=True),
            ),
            ("Mamba block", f"960 x {length}", inputs[:1], block.gated_scan, without_kernels(block.gated_scan)),
        ]
    for keys in (6,) if args.quick else (6, 16):
        inputs = [random(g, 960, 6, CHANNELS), random(g, 960, keys, CHANNELS), random(g, 960, keys, CHANNELS)]
        cases.append(
            (
                "attention",
                f"960 x 6 on {keys}",
                inputs,
                lambda q, k, v: FusedAttention.apply(q, k, v, None, HEADS),
                lambda q, k, v: heads_attention(q, k, v, None, HEADS),
            )
        )
    # the static encoder's 16 history queries per agent (and the dynamic encoder's 6) on the keys of its scene,
    # padded to the batch's largest scene (the accuracy set: about 500 agents in 32 scenes, 70 key slots): the
    # fused kernel reading each scene's keys in place for the scene's agents, or on keys gathered per agent
    scenes = torch.randint(1, 31, (32,), generator=g)
    scenes = (scenes * 500 / scenes.sum()).long().clamp(min=1)
    batch = torch.repeat_interleave(torch.arange(32), scenes)
    offsets = torch.nn.functional.pad(scenes.cumsum(0), (1, 0))
    keep = torch.arange(70)[None] < scenes[:, None]
    per_agent = lambda t: t.index_select(0, batch)  # noqa: E731
    for queries in (16, 6):
        inputs = [random(g, len(batch), queries, CHANNELS), random(g, 32, 70, CHANNELS), random(g, 32, 70, CHANNELS)]
        cases.append(
            (
                "attention",
                f"{len(batch)} x {queries} on 32 scenes' 70",
                inputs,
                {
                    "fused, scene keys in place": lambda q, k, v: FusedAttention.apply(q, k, v, keep, HEADS, offsets),
                    "fused, keys gathered": lambda q, k, v: FusedAttention.apply(
                        q, per_agent(k), per_agent(v), per_agent(keep), HEADS
                    ),
                    "pytorch": lambda q, k, v: heads_attention(q, per_agent(k), per_agent(v), ~per_agent(keep), HEADS),
                },
            )
        )
    cases.append(("pair layer", "27840 pairs", pair_layer_inputs(960, 29, g), FusedPairLayer.apply, torch_pair_layer))
    rows, result = [], {"threads": torch.get_num_threads()}
    for case, shape, inputs, *implementations in cases:
        named = implementations[0] if len(implementations) == 1 else dict(zip(("fused", "pytorch"), implementations))
        for impl, fn in named.items():
            repeats = 5 if args.quick or (impl == "pytorch" and case in ("scan", "Mamba block")) else 15
            measured = timings(fn, inputs, repeats)
            key = f"{case}_{impl}_{shape}".replace(", ", "_").replace(" ", "_").replace("+", "_").replace("'", "")
            result[key] = {name: {"median_ms": m, "min_ms": low} for name, (m, low) in measured.items()}
            cells = {f"{name} ms (median / min)": f"{m:.1f} / {low:.1f}" for name, (m, low) in measured.items()}
            rows.append({"kernel": case, "shape": shape, "implementation": impl, **cells})
    print(
        f"{CHANNELS} channels, {STATES} states, {HEADS} heads, {torch.get_num_threads()} threads"
        f" (OMP_NUM_THREADS={os.environ.get('OMP_NUM_THREADS', 'unset')})"
    )
    print(table(rows, list(rows[0])))
    write(__file__, args.out, result)


if __name__ == "__main__":
    main()
