"""``swift-pyg train``: one run from a configuration, with what it trained and scored printed."""

from __future__ import annotations

import time
from pathlib import Path

from ..train.fit import train


def train_run(config: dict, out: str | Path, resume: bool = False, force: bool = False) -> dict:
    """Train ``config`` into the run folder ``out`` (``resume``: from its last checkpoint, under the same settings
    unless ``force``) and print the epochs, steps, checkpoint and test metrics; returns
    :func:`~swift_pyg.train.train`'s summary."""
    start = time.perf_counter()
    summary = train(config, out, resume=resume, force=force)
    print(f"trained {summary['epochs']} epochs ({summary['global_step']} steps) in "
          f"{time.perf_counter() - start:.0f} s; checkpoint {summary['checkpoint']}")  # fmt: skip
    print("test: " + ", ".join(f"{k.removeprefix('test_')} {v:.3f}" for k, v in summary["test"].items()))
    return summary
