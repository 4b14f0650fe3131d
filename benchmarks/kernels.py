"""The fused CPU kernels of swift_pyg.kernels against the PyTorch operations they replace.

    python benchmarks/kernels.py [--quick] [--out DIR]

The selective scan and the causal convolution + SiLU of a Mamba block at the shapes of a
benchmarks/model.py batch (32 scenes x 30 agents = 960 sequences of 16 history steps, or 28 for the hybrid
decoder's joint sequence; 64 channels, 8 states; gate, step-size bias and softplus as Mamba uses them):
forward (no autograd) and forward + backward, median and minimum of the repeats (this shared machine's
timings vary by +-25 %; the minimum is the steadier figure for comparing versions). Writes kernels.json.
"""
from __future__ import annotations

import os
import statistics
import sys

from _common import call_spans, parser, table, with_malloc_settings, write

with_malloc_settings()  # before anything allocates, as benchmarks/model.py

import torch  # noqa: E402
import torch.nn.functional as F  # noqa: E402

from swift_pyg import kernels  # noqa: E402
from swift_pyg.nn import Mamba  # noqa: E402
from swift_pyg.nn.fused import FusedCausalConvSiLU, FusedScan  # noqa: E402
from swift_pyg.nn.mamba import torch_selective_scan  # noqa: E402

CHANNELS, STATES = 64, 8


def scan_inputs(sequences: int, length: int, generator: torch.Generator) -> list:
    def rand(*shape, scale=1.0):
        return (torch.randn(*shape, generator=generator) * scale).requires_grad_()
    A = (-torch.arange(1, STATES + 1, dtype=torch.float).expand(CHANNELS, STATES)).contiguous().requires_grad_()
    u, delta, z = rand(sequences, length, CHANNELS), rand(sequences, length, CHANNELS, scale=0.5), \
        rand(sequences, length, CHANNELS)
    B, C = rand(sequences, length, STATES), rand(sequences, length, STATES)
    D, bias = torch.ones(CHANNELS).requires_grad_(), (torch.rand(CHANNELS, generator=generator) * -3).requires_grad_()
    return [u, delta, A, B, C, D, z, bias, torch.ones(sequences, length, dtype=torch.bool)]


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
    weight, bias = block.conv.weight.squeeze(1), block.conv.bias
    cases = {
        "scan": (lambda *a: FusedScan.apply(*a[:8], a[8], True, False),
                 lambda *a: torch_selective_scan(*a[:8], mask=a[8], delta_softplus=True)),
        "conv+SiLU": (lambda u: FusedCausalConvSiLU.apply(u, weight, bias, False),
                      lambda u: F.silu(block.causal_conv(u))),
    }
    rows, result = [], {"threads": torch.get_num_threads()}
    for length in ((16,) if args.quick else (16, 28)):
        inputs = scan_inputs(960, length, torch.Generator().manual_seed(length))
        for case, (fused, reference) in cases.items():
            case_inputs = inputs if case == "scan" else inputs[:1]
            for impl, fn in (("fused", fused), ("pytorch", reference)):
                repeats = 5 if args.quick or impl == "pytorch" else 15
                measured = timings(fn, case_inputs, repeats)
                key = f"{case}_{impl}_960x{length}"
                result[key] = {name: {"median_ms": m, "min_ms": low} for name, (m, low) in measured.items()}
                cells = {f"{name} ms (median / min)": f"{m:.1f} / {low:.1f}" for name, (m, low) in measured.items()}
                rows.append({"kernel": case, "sequences x steps": f"960 x {length}", "implementation": impl, **cells})
    print(f"{CHANNELS} channels, {STATES} states, {torch.get_num_threads()} threads"
          f" (OMP_NUM_THREADS={os.environ.get('OMP_NUM_THREADS', 'unset')})")
    print(table(rows, list(rows[0])))
    write(__file__, args.out, result)


if __name__ == "__main__":
    main()
