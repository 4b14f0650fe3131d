"""The CPU thread policy of training and evaluation: how many intra-op threads PyTorch (and the fused kernels)
use, ``trainer.threads`` of a run configuration.

``trainer.threads: null`` (the default) is ``auto``: every core this process may run on (its CPU affinity, at most
``OMP_NUM_THREADS`` where that is set) less those that other processes keep busy, read from the kernel's count
of runnable tasks when training starts, at every epoch and every :data:`RECHECK_S` seconds within one.
``benchmarks/training_throughput.py`` measures
both settings: on a quiet machine two threads train faster than one, but the fused kernels' and PyTorch's
parallel regions wait for their slowest thread, so a thread that shares its core with another process stalls
the others at every region, and the step gets many times slower than with one thread. A whole number fixes the
count (``trainer.threads=1`` for two jobs on a two-core machine).
"""

from __future__ import annotations

import os
import statistics
import time
from contextlib import contextmanager
from pathlib import Path

import torch

#: Reads of the runnable-task count per decision (their median), and the pause between them (s).
SAMPLES, PAUSE = 5, 0.02
#: Seconds of training between two decisions of the auto policy within an epoch (each costs about
#: ``SAMPLES * PAUSE``): a load that comes or goes mid-epoch moves the thread count within this time, not at the
#: next epoch.
RECHECK_S = 30.0


def usable_cores() -> int:
    """The cores this process may run on (its affinity where the platform tells it), at most ``OMP_NUM_THREADS``."""
    cores = len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else os.cpu_count() or 1
    limit = os.environ.get("OMP_NUM_THREADS", "")
    return max(1, min(cores, int(limit))) if limit.isdigit() and int(limit) > 0 else cores


def _runnable_elsewhere() -> int | None:
    """Runnable tasks of other processes now: the kernel's count (``/proc/loadavg``) less this process's running
    threads; None where the platform does not say."""
    try:
        running = int(Path("/proc/loadavg").read_text().split()[3].split("/")[0])
        states = [stat.read_text().rsplit(")", 1)[1].split()[0] for stat in Path("/proc/self/task").glob("*/stat")]
    except (OSError, ValueError, IndexError):
        return None
    return max(0, running - states.count("R"))


def busy_cores_elsewhere() -> int:
    """How many cores other processes keep busy: the median of :data:`SAMPLES` reads (0 where unknown)."""
    reads = []
    for index in range(SAMPLES):
        value = _runnable_elsewhere()
        if value is None:
            return 0
        reads.append(value)
        if index + 1 < SAMPLES:
            time.sleep(PAUSE)
    return int(statistics.median(reads))


def resolve_threads(threads: int | None, processes: int = 1) -> int:
    """The thread count of a ``trainer.threads`` value: itself, or (``None``, auto) the usable cores less those busy
    elsewhere, shared by this machine's ``processes`` training processes (DDP ranks); at least 1."""
    if threads is None:
        free = usable_cores() - busy_cores_elsewhere()
        return max(1, free // max(1, processes))
    if isinstance(threads, bool) or not isinstance(threads, int) or threads < 1:
        raise ValueError(f"trainer.threads must be a whole number >= 1 or null (auto), got {threads!r}")
    return threads


@contextmanager
def cpu_threads(threads: int | None = None):
    """Run the block with :func:`resolve_threads` ``(threads)`` intra-op threads, then restore the previous
    count."""
    previous = torch.get_num_threads()
    torch.set_num_threads(resolve_threads(threads))
    try:
        yield
    finally:
        torch.set_num_threads(previous)
