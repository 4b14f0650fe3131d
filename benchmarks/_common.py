"""Shared helpers for the benchmark scripts: arguments, a printed table and the JSON result file."""

from __future__ import annotations

import argparse
import os
import sys
import time
from contextlib import contextmanager
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]

# glibc returns the many ~MB temporaries of a training step to the OS and faults them back in (most of the
# time then goes to the kernel); larger malloc thresholds keep them (jemalloc or tcmalloc via LD_PRELOAD do
# the same job).
MALLOC_ENV = {
    "MALLOC_MMAP_THRESHOLD_": str(1 << 30),
    "MALLOC_TRIM_THRESHOLD_": str(1 << 30),
    "MALLOC_TOP_PAD_": str(1 << 29),
}


def with_malloc_settings():
    """Re-run the calling script with :data:`MALLOC_ENV` (glibc reads it at start-up only); call it before
    anything allocates."""
    if any(os.environ.get(k) != v for k, v in MALLOC_ENV.items()):
        os.execve(sys.executable, [sys.executable, *sys.argv], {**os.environ, **MALLOC_ENV})


def call_spans(fn, repeats: int) -> list[tuple[float, float]]:
    """``(start, end)`` ``time.perf_counter()`` readings of ``repeats`` calls of ``fn``, after one warm-up call."""
    fn()
    spans = []
    for _ in range(repeats):
        start = time.perf_counter()
        fn()
        spans.append((start, time.perf_counter()))
    return spans


@contextmanager
def threads(count: int):
    """Run the block with ``count`` intra-op threads, then restore the previous number."""
    import torch

    previous = torch.get_num_threads()
    torch.set_num_threads(count)
    try:
        yield
    finally:
        torch.set_num_threads(previous)


def parser(description: str) -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(description=description)
    p.add_argument("--out", default=str(REPO / "benchmarks" / "results"), help="folder for <script>.json")
    p.add_argument("--quick", action="store_true", help="a small version that runs in well under a minute")
    return p


def ngsim_parser(description: str, root: str | None = str(REPO / "data" / "ngsim")) -> argparse.ArgumentParser:
    """:func:`parser` with ``--raw`` (NGSIM US-101 files, by default ``../shared/data``) and ``--root``."""
    p = parser(description)
    p.add_argument("--raw", default=str(REPO.parent / "shared" / "data" / "ngsim" / "us101"))
    p.add_argument(
        "--root",
        default=root,
        help="dataset cache folder (if not given: " + ("a temporary one)" if root is None else f"{root})"),
    )
    return p


def selected(p: argparse.ArgumentParser, text: str, choices, what: str) -> list[str]:
    """The comma-separated names of ``text``, each one of ``choices`` (else a parser error naming ``what``)."""
    names = [n.strip() for n in text.split(",") if n.strip()]
    unknown = sorted(set(names) - set(choices))
    if unknown:
        p.error(f"unknown {what} {unknown}; choose from {', '.join(choices)}")
    return names


def table(rows: list[dict], columns: list[str]) -> str:
    cells = [[str(r[c]) for c in columns] for r in rows]
    widths = [max(len(c), *(len(row[i]) for row in cells)) for i, c in enumerate(columns)]
    line = lambda values: "  ".join(v.rjust(w) for v, w in zip(values, widths))  # noqa: E731
    return "\n".join([line(columns), line(["-" * w for w in widths])] + [line(row) for row in cells])


def write(script: str, out: str, result: dict, markdown: str | None = None) -> Path:
    """``<out>/<script>.json`` (and ``.md`` with a Markdown table) by the package's one report writer."""
    from swift_pyg.report_io import write_report

    path = write_report(out, Path(script).stem, result, markdown, Path(script).stem)
    print(f"wrote {path}")
    return path


def synthetic_scene(n: int, seed: int):
    """A synthetic highway scene of ``n`` agents on 4 lanes (16 history and 25 future steps at 5 Hz, constant
    velocities) with E_op precomputed, as in training with the SmallWorldGraph pre-transform."""
    import torch
    from torch_geometric.data import Data

    from swift_pyg.smallworld import small_world_edges

    g = torch.Generator().manual_seed(seed)
    start = torch.stack((torch.rand(n, generator=g) * n / 4 * 25, torch.randint(0, 4, (n,), generator=g) * 3.7), -1)
    velocity = torch.stack((15 + 10 * torch.rand(n, generator=g), 0.3 * torch.randn(n, generator=g)), -1)
    t = torch.arange(-15, 26, dtype=torch.float) * 0.2
    track = start[:, None] + velocity[:, None] * t[None, :, None]
    x = torch.cat((track[:, :16], velocity[:, None].expand(n, 16, 2)), -1)
    data = Data(
        x=x,
        x_mask=torch.ones(n, 16, dtype=torch.bool),
        pos=track[:, 15],
        y=track[:, 16:],
        y_mask=torch.ones(n, 25, dtype=torch.bool),
        target_mask=torch.arange(n) == 0,
        dt=0.2,
    )
    data.edge_index = small_world_edges(data, self_loops=False, generator=torch.Generator().manual_seed(seed))
    return data
