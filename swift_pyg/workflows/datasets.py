"""``swift-pyg prepare``: a dataset cut, labelled and cached once for every command that reads it, and the run
configuration the dataset commands build from their flags."""

from __future__ import annotations

import json

from ..config import dataset_from_config, load_config
from ..data.splits import SPLITS


def dataset_config(files=None, overrides=(), **flags) -> dict:
    """The run configuration of a dataset command: the configuration ``files``, then ``flags`` (dotted keys
    such as ``data.source`` or ``data.options.minutes``; ``None`` leaves a key as it is), then ``overrides``."""
    given = [f"{key}={value}" for key, value in flags.items() if value is not None]
    return load_config(files, [*given, *overrides])


def prepare(config: dict, rebuild: bool = False) -> dict:
    """Build (or read; ``rebuild``: build again) the cache of every split of ``config``'s dataset; print the
    windows per split and the loader's report (what was kept and skipped), which it returns."""
    config = {**config, "data": {**config["data"], "rebuild": config["data"]["rebuild"] or rebuild}}
    for split in SPLITS:
        dataset = dataset_from_config(config, split)
        print(f"{split}: {len(dataset)} windows in {dataset.processed_dir}")
    print(json.dumps(dataset.report, indent=2))
    return dataset.report
