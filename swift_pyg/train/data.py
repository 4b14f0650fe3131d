"""Datasets of a run and their Lightning data module."""
from __future__ import annotations

import lightning as L
from torch.utils.data import DistributedSampler, Sampler
from torch_geometric.loader import DataLoader
from torch_geometric.transforms import Compose

from ..data import FILE_DATASETS, SimulatedTraffic, regime_scenarios, sumo_regime_scenarios
from ..flow import FlowRegimeLabel
from ..smallworld import SmallWorldGraph
from .config import ConfigError, window_config

SIMULATED = {"sim": regime_scenarios, "sumo": sumo_regime_scenarios}


def pre_transform(data: dict) -> Compose:
    """Regime labels and E_op (the learner's target; alpha, beta of the scene's regime), cached once."""
    return Compose([FlowRegimeLabel(), SmallWorldGraph(per_regime=data["per_regime_graph"], varphi=data["varphi"],
                                                       self_loops=False)])


def make_dataset(data: dict, split: str, seed: int = 0, log: bool = True):
    """The ``split`` of the dataset that ``data`` (a configuration's data section) names."""
    kwargs = dict(config=window_config({"data": data}), pre_transform=pre_transform(data), log=log)
    if data["source"] in FILE_DATASETS:
        if not data["raw"]:
            raise ConfigError(f"config key 'data.raw': data.source {data['source']!r} needs the folder of raw files")
        return FILE_DATASETS[data["source"]](data["root"], split, raw_dir=data["raw"], **kwargs)
    if data["source"] in SIMULATED:
        return SimulatedTraffic(data["root"], split, scenarios=SIMULATED[data["source"]](data["minutes"], seed),
                                **kwargs)
    raise ConfigError(f"config key 'data.source': {data['source']!r} is not one of {[*SIMULATED, *FILE_DATASETS]}")


class ShardSampler(Sampler):
    """Every ``world``-th index from ``rank``, in order and without padding (evaluation over ranks counts
    every window exactly once)."""

    def __init__(self, length: int, rank: int = 0, world: int = 1):
        self.indices = range(rank, length, world)

    def __iter__(self):
        return iter(self.indices)

    def __len__(self) -> int:
        return len(self.indices)


class TrajectoryDataModule(L.LightningDataModule):
    """Train / val / test splits of a configuration's dataset.

    ``data.batch_size`` is the global batch: each of the trainer's ``world_size`` processes takes
    ``batch_size / world_size`` scenes. Training order is a permutation seeded by ``(seed, epoch)``
    (``DistributedSampler``), so a run resumed from an epoch-end checkpoint sees the same batches as an
    uninterrupted one, and a DDP run the same global batches as a single process.
    """

    def __init__(self, data: dict, seed: int = 0):
        super().__init__()
        self.data, self.seed, self.sets = data, seed, {}

    def prepare_data(self):
        for split in ("train", "val", "test"):
            make_dataset(self.data, split, self.seed)

    def setup(self, stage: str | None = None):
        for split in ("train", "val", "test"):
            self.sets.setdefault(split, make_dataset(self.data, split, self.seed, log=False))

    def _world(self) -> tuple[int, int]:
        trainer = self.trainer
        return (trainer.global_rank, trainer.world_size) if trainer is not None else (0, 1)

    def _per_rank_batch(self, world: int) -> int:
        size = self.data["batch_size"]
        if size % world:
            raise ConfigError(f"config key 'data.batch_size': {size} does not split over {world} processes")
        return size // world

    def train_dataloader(self):
        rank, world = self._world()
        sampler = DistributedSampler(self.sets["train"], num_replicas=world, rank=rank, shuffle=True, seed=self.seed)
        return DataLoader(self.sets["train"], batch_size=self._per_rank_batch(world), sampler=sampler,
                          num_workers=self.data["num_workers"], persistent_workers=self.data["num_workers"] > 0)

    def _eval_loader(self, split: str):
        rank, world = self._world()
        dataset = self.sets[split]
        return DataLoader(dataset, batch_size=2 * self._per_rank_batch(world),
                          sampler=ShardSampler(len(dataset), rank, world), num_workers=self.data["num_workers"])

    def val_dataloader(self):
        return self._eval_loader("val")

    def test_dataloader(self):
        return self._eval_loader("test")
