"""The CPU thread policy beside another job: SWIFT's training steps under each ``trainer.threads`` setting while a
second process runs for part of the time.

    python benchmarks/thread_policy.py [--policies auto,2,1] [--data accuracy_sim|synthetic] [--quiet-s 45]
        [--load-s 90] [--load-threads 1] [--quick] [--out DIR]

Each policy trains SWIFT in the Lightning loop ``swift-pyg train`` builds (the data as
``benchmarks/training_throughput.py`` reads them, learning rate 0 so that every step does the same work) for
``--quiet-s`` seconds alone, ``--load-s`` seconds beside a competing job, and ``--quiet-s`` seconds alone again.
The job is what a user starts beside training: a PyTorch loop of matrix products on ``--load-threads`` threads,
its rate measured alone first and beside every policy. Per policy and phase: the training steps, their median
time, steps per second over the phase, the thread counts the steps ran at; for ``auto`` how long it took to
give a core to the job and to take it back (``swift_pyg.train.threads``: the policy decides again every
``RECHECK_S`` seconds). Writes ``thread_policy.json``, ``.md`` and ``.png`` (step times over time, the job's
window shaded).
"""

from __future__ import annotations

import statistics
import subprocess
import sys
import tempfile
import time
from collections import Counter
from pathlib import Path

from _common import REPO, parser, selected, with_malloc_settings, write

with_malloc_settings()  # before anything allocates, as in training

import lightning as L  # noqa: E402
import torch  # noqa: E402
from training_throughput import DATA, config_of, loaders  # noqa: E402

from swift_pyg.report_io import markdown_table  # noqa: E402
from swift_pyg.train.fit import build_module, build_trainer  # noqa: E402
from swift_pyg.train.threads import usable_cores  # noqa: E402
from swift_pyg.viz.backend import subplots  # noqa: E402

#: ``--policies`` names and their ``trainer.threads`` values.
POLICIES = {"auto": None, "1": 1, "2": 2}
PHASES = ("alone before", "beside the job", "alone after")
#: The competing job: matrix products until terminated, then its products per second on stdout.
JOB = """
import signal, sys, time, torch
torch.set_num_threads(int(sys.argv[1]))
signal.signal(signal.SIGTERM, lambda *_: sys.exit(0))
a, count, start = torch.randn(384, 384), 0, time.perf_counter()
print("ready", flush=True)
try:
    while True:
        a = torch.tanh(a @ a)
        count += 1
finally:
    print(count / (time.perf_counter() - start), flush=True)
"""


class Job:
    """The competing process: started on :meth:`start`, its products per second from :meth:`stop`."""

    def __init__(self, threads: int):
        self.threads, self.process = threads, None

    def start(self) -> None:
        """Start the job and return once it computes (PyTorch imported)."""
        self.process = subprocess.Popen(
            [sys.executable, "-c", JOB, str(self.threads)], stdout=subprocess.PIPE, text=True
        )
        if self.process.stdout.readline().strip() != "ready":
            raise RuntimeError(f"the competing job did not start (exit code {self.process.wait()})")

    def stop(self) -> float:
        self.process.terminate()
        out, _ = self.process.communicate(timeout=60)
        self.process = None
        return float(out.strip())


def job_alone(threads: int, seconds: float) -> float:
    job = Job(threads)
    job.start()
    time.sleep(seconds)
    return job.stop()


class Timeline(L.Callback):
    """Every training step's ``(start s, seconds, threads)``; starts the job ``quiet_s`` seconds after the first
    step, stops it ``load_s`` after it computes and training ``quiet_s`` after that. Runs after the thread policy's
    callback, so a step's thread count is the one it trained with."""

    def __init__(self, job: Job, quiet_s: float, load_s: float):
        self.job, self.quiet_s, self.load_s = job, quiet_s, load_s
        self.t0, self.begun, self.steps, self.job_rate, self.window = None, None, [], None, None

    def on_train_batch_start(self, trainer, pl_module, batch, batch_idx):
        now = time.perf_counter()
        self.t0 = now if self.t0 is None else self.t0
        t = now - self.t0
        if self.window is None and t >= self.quiet_s:
            self.job.start()
            t = time.perf_counter() - self.t0  # the window opens once the job computes
            self.window = [t, None]
        elif self.window is not None and self.window[1] is None and t >= self.window[0] + self.load_s:
            self.job_rate = self.job.stop()
            self.window[1] = t
        if self.window is not None and self.window[1] is not None and t >= self.window[1] + self.quiet_s:
            trainer.should_stop = True
        self.begun = (t, torch.get_num_threads())

    def on_train_batch_end(self, trainer, pl_module, outputs, batch, batch_idx):
        start, threads = self.begun
        self.steps.append((start, time.perf_counter() - self.t0 - start, threads))

    def teardown(self, trainer, pl_module, stage):
        if self.job.process is not None:  # training ended inside the window
            self.job_rate = self.job.stop()
            self.window[1] = self.steps[-1][0] + self.steps[-1][1]


def run_policy(config: dict, train_loader, val_loader, work: Path, job: Job, quiet_s: float, load_s: float):
    module = build_module(config)
    timeline = Timeline(job, quiet_s, load_s)
    with tempfile.TemporaryDirectory(dir=work) as run:
        trainer = build_trainer(config, Path(run), quiet=True)
        trainer.callbacks.append(timeline)  # after CPUThreads
        trainer.fit(module, train_dataloaders=train_loader, val_dataloaders=val_loader)
    return timeline


def phase_of(t: float, window: list) -> str:
    return PHASES[0] if t < window[0] else PHASES[1] if t < window[1] else PHASES[2]


def seconds_to(steps: list, at: float, count) -> float | None:
    """Seconds from ``at`` to the first step after it whose thread count passes ``count``; None where none does, or
    where the last step before ``at`` passed it already (nothing to adapt)."""
    before = [n for s, _, n in steps if s < at]
    if before and count(before[-1]):
        return None
    return next((s - at for s, _, n in steps if s >= at and count(n)), None)


def summarise(timeline: Timeline, top: int) -> dict:
    steps, window = timeline.steps, timeline.window
    bounds = {
        PHASES[0]: (0.0, window[0]),
        PHASES[1]: tuple(window),
        PHASES[2]: (window[1], steps[-1][0] + steps[-1][1]),
    }
    phases = {}
    for name in PHASES:
        mine = [(s, d, n) for s, d, n in steps if phase_of(s, window) == name]
        span = bounds[name][1] - bounds[name][0]
        phases[name] = {
            "steps": len(mine),
            "median_step_s": statistics.median(d for _, d, _ in mine) if mine else None,
            "steps_per_s": len(mine) / span if span > 0 else None,
            "threads": dict(Counter(n for _, _, n in mine)),
        }
    return {
        "phases": phases,
        "job_window_s": window,
        "job_products_per_s": timeline.job_rate,
        "seconds_to_give_a_core": seconds_to(steps, window[0], lambda n: n < top),
        "seconds_to_take_it_back": seconds_to(steps, window[1], lambda n: n == top),
        "steps": steps,
    }


def plot(results: dict, path: Path) -> None:
    fig, ax = subplots(figsize=(7, 3.8))
    for policy, r in results.items():
        starts, seconds, _ = zip(*r["steps"])
        ax.plot(starts, seconds, ".", markersize=2, label=f"threads {policy}")
    window = next(iter(results.values()))["job_window_s"]
    ax.axvspan(*window, color="0.9", label="the job beside training")
    ax.set(xlabel="seconds of training", ylabel="step (s)", yscale="log", title="SWIFT's training steps beside a job")
    ax.legend(markerscale=4, fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=110)


def main():
    p = parser(__doc__)
    p.add_argument("--policies", default=",".join(POLICIES), help="trainer.threads settings, comma-separated")
    p.add_argument("--data", default="accuracy_sim", choices=list(DATA), help="the training batches")
    p.add_argument("--quiet-s", type=float, default=45.0, help="seconds alone before and after the job")
    p.add_argument("--load-s", type=float, default=90.0, help="seconds beside the job")
    p.add_argument("--load-threads", type=int, default=1, help="the job's threads")
    p.add_argument("--work", default=str(REPO / "benchmarks" / "results" / "throughput"), help="dataset caches")
    args = p.parse_args()
    policies = selected(p, args.policies, POLICIES, "policies")
    data = "synthetic" if args.quick else args.data
    if args.quick:
        args.quiet_s, args.load_s = min(args.quiet_s, 1.0), min(args.load_s, 2.0)
    work = Path(args.work)
    work.mkdir(parents=True, exist_ok=True)
    config = config_of(data, "swift", work / "data", 1, args.quick, 1, "32-true")
    # the callback ends training (the epochs' validation and checkpoints in between, as in training)
    config["trainer"].update(limit_train_batches=None, max_epochs=10_000, patience=10_000, progress_bar=False)
    train_loader, val_loader = loaders(config, data, 20 if args.quick else 1, args.quick)
    top = usable_cores()
    alone = job_alone(args.load_threads, min(args.load_s, 15.0))
    results = {}
    for policy in policies:
        config["trainer"]["threads"] = POLICIES[policy]
        timeline = run_policy(config, train_loader, val_loader, work, Job(args.load_threads), args.quiet_s, args.load_s)
        results[policy] = summarise(timeline, top)
        print(f"threads {policy}: done", file=sys.stderr)
    rows = []
    for policy, r in results.items():
        for name, f in r["phases"].items():
            share = r["job_products_per_s"] / alone if name == PHASES[1] and r["job_products_per_s"] else None
            rows.append([policy, name, f["steps"], f"{f['median_step_s']:.3f}" if f["steps"] else "-",
                         f"{f['steps_per_s']:.2f}", ", ".join(f"{n}: {c}" for n, c in sorted(f["threads"].items())),
                         f"{share:.2f}" if share else ""])  # fmt: skip
    auto = results.get("auto")
    within = lambda v: "- (see the thread counts)" if v is None else f"{v:.1f} s"  # noqa: E731
    adapt = (
        f"- auto: gave a core to the job {within(auto['seconds_to_give_a_core'])} after it started, took it back "
        f"{within(auto['seconds_to_take_it_back'])} after it ended"
        if auto
        else ""
    )
    heading = (
        f"SWIFT on {data}, {top} usable cores; the job: matrix products on {args.load_threads} thread(s), "
        f"{alone:.1f} per second alone; {args.quiet_s:g} s alone, {args.load_s:g} s beside it, {args.quiet_s:g} s "
        "alone (thread counts: steps at each count; job speed: its rate beside training over its rate alone)."
    )
    columns = ["threads", "phase", "steps", "median step s", "steps / s", "thread counts", "job speed"]
    text = "\n\n".join([heading, markdown_table(columns, rows), adapt])
    print(text)
    result = {"data": data, "usable_cores": top, "job_threads": args.load_threads, "job_products_per_s_alone": alone,
              "quiet_s": args.quiet_s, "load_s": args.load_s, "policies": results}  # fmt: skip
    path = write(__file__, args.out, result, text)
    plot(results, path.with_suffix(".png"))


if __name__ == "__main__":
    main()
