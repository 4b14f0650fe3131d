"""The Lightning data module of a run's datasets."""

from __future__ import annotations

import lightning as L
from torch.utils.data import DistributedSampler, Sampler
from torch_geometric.loader import DataLoader

from ..config import ConfigError, dataset_from_config
from ..data import FOLLOW_BATCH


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
    uninterrupted one, and a DDP run the same global batches as a single process (each process's loss is the
    mean over its own scored agents, so with scenes scoring several agents, ``per_segment``, the processes'
    means are averaged as equals).
    """

    def __init__(self, config: dict):
        super().__init__()
        self.config, self.data, self.seed, self.sets = config, config["data"], config["seed"], {}

    def prepare_data(self):
        for split in ("train", "val", "test"):
            dataset_from_config(self.config, split)

    def setup(self, stage: str | None = None):
        for split in ("train", "val", "test"):
            self.sets.setdefault(split, dataset_from_config(self.config, split, log=False))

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
        return DataLoader(
            self.sets["train"],
            batch_size=self._per_rank_batch(world),
            sampler=sampler,
            follow_batch=FOLLOW_BATCH,
            num_workers=self.data["num_workers"],
            persistent_workers=self.data["num_workers"] > 0,
        )

    def _eval_loader(self, split: str):
        rank, world = self._world()
        dataset = self.sets[split]
        return DataLoader(
            dataset,
            batch_size=2 * self._per_rank_batch(world),
            sampler=ShardSampler(len(dataset), rank, world),
            follow_batch=FOLLOW_BATCH,
            num_workers=self.data["num_workers"],
        )

    def val_dataloader(self):
        return self._eval_loader("val")

    def test_dataloader(self):
        return self._eval_loader("test")
