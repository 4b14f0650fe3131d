"""How long building a dataset's cache takes, stage by stage, for the real recordings on hand and the simulator.

    python benchmarks/data_processing.py [--datasets ngsim,commonroad,sim] [--repeats 2] [--quick] [--out DIR]

Each dataset is built from its shipped configuration (``ngsim``: the US-101 file; ``commonroad``: the 27 US-101
scenarios; ``sim``: :data:`SIM_MINUTES` simulated minutes per regime) into a fresh temporary folder, every split,
its pre-transform included (regime labels and E_op), in one thread. The stages: simulating (``sim`` only),
reading the raw files, cutting the windows (the scenes in their targets' frames, :func:`cut_windows`), the scenes
as PyG ``Data`` (:func:`scene_to_data`), the pre-transform, and collating and saving each split; ``other`` is the
rest of the build (splits, the report, the cache's checks). The fastest of ``--repeats`` builds is kept. Writes
``data_processing.json`` / ``.md``. ``--quick``: the simulator alone, on a quarter of a minute.
"""

from __future__ import annotations

import tempfile
import time
from collections import Counter
from contextlib import contextmanager
from pathlib import Path

from swift_pyg.report_io import markdown_table

from _common import REPO, parser, selected, threads, write

SHARED = REPO.parent / "shared" / "data"
#: The datasets, their shipped configuration and the folder of their raw files (None: simulated).
DATASETS = {
    "ngsim": ("ngsim", SHARED / "ngsim" / "us101"),
    "commonroad": ("commonroad", SHARED / "commonroad" / "US101"),
    "sim": ("sim", None),
}
SIM_MINUTES = 2.0
STAGES = ("simulate", "read", "cut windows", "to Data", "pre-transform", "collate and save", "other")


@contextmanager
def stage_clock():
    """The seconds spent in each stage of a dataset build inside the block (a Counter filled as it runs)."""
    from torch_geometric.data import InMemoryDataset

    from swift_pyg.data import recording, simulated

    spent, depth = Counter(), Counter()

    def timed(owner, name, stage):
        original = getattr(owner, name)

        def run(*args, **kwargs):  # the outermost call only (a Compose applies its transforms through it again)
            depth[stage] += 1
            start = time.perf_counter()
            try:
                return original(*args, **kwargs)
            finally:
                depth[stage] -= 1
                if not depth[stage]:
                    spent[stage] += time.perf_counter() - start

        return original, run

    patches = [
        (recording, "cut_windows", "cut windows"),
        (recording, "scene_to_data", "to Data"),
        (recording, "apply_transform", "pre-transform"),
        (recording.TrackRecordingDataset, "split_scenes", "read and cut"),
        (simulated.SimulatedTraffic, "download", "simulate"),
    ]
    originals = []
    for owner, name, stage in patches:
        original, run = timed(owner, name, stage)
        originals.append((owner, name, original))
        setattr(owner, name, run)
    save = InMemoryDataset.__dict__["save"]

    def timed_save(cls, data_list, path):
        start = time.perf_counter()
        save.__func__(cls, data_list, path)
        spent["collate and save"] += time.perf_counter() - start

    InMemoryDataset.save = classmethod(timed_save)
    try:
        yield spent
    finally:
        InMemoryDataset.save = save
        for owner, name, original in originals:
            setattr(owner, name, original)


def build(name: str, minutes: float) -> dict:
    """Build every split of dataset ``name`` once, in a temporary folder: the seconds per stage and the scenes."""
    from swift_pyg.config import dataset_from_config, load_config

    config_name, raw = DATASETS[name]
    with tempfile.TemporaryDirectory() as root:
        overrides = [f"data.root={root}"]
        overrides += [f"data.options.minutes={minutes}"] if raw is None else [f"data.raw={raw}"]
        config = load_config(config_name, overrides)
        with stage_clock() as spent:
            start = time.perf_counter()
            scenes = sum(len(dataset_from_config(config, split, log=False)) for split in ("train", "val", "test"))
            total = time.perf_counter() - start
    seconds = {stage: spent[stage] for stage in STAGES}
    seconds["read"] = spent["read and cut"] - spent["cut windows"]
    seconds["other"] = total - sum(v for k, v in seconds.items() if k != "other")
    return {"scenes": scenes, "seconds": seconds, "total": total}


def main():
    p = parser(__doc__)
    p.add_argument("--datasets", default=",".join(DATASETS), help="datasets, comma-separated")
    p.add_argument("--repeats", type=int, default=2, help="builds per dataset; the fastest is kept")
    args = p.parse_args()
    names = ["sim"] if args.quick else selected(p, args.datasets, DATASETS, "datasets")
    missing = [n for n in names if DATASETS[n][1] is not None and not Path(DATASETS[n][1]).is_dir()]
    if missing:
        p.error(f"no raw files for {missing} (../shared/data beside the repository)")
    minutes = 0.25 if args.quick else SIM_MINUTES
    results = {}
    with threads(1):
        for name in names:
            runs = [build(name, minutes) for _ in range(args.repeats)]
            results[name] = min(runs, key=lambda r: r["total"])
    columns = ["dataset", "scenes", *STAGES, "total s"]
    rows = [
        [n, r["scenes"], *(f"{r['seconds'][s]:.2f}" for s in STAGES), f"{r['total']:.2f}"] for n, r in results.items()
    ]
    text = markdown_table(columns, rows)
    print(text)
    write(__file__, args.out, {"sim_minutes": minutes, "repeats": args.repeats, "datasets": results}, text)


if __name__ == "__main__":
    main()
