"""Training runs: a configuration in, checkpoints, CSV logs and test metrics out."""

from __future__ import annotations

import json
import logging
import time
import warnings
from contextlib import contextmanager
from pathlib import Path

import lightning as L
import torch
import yaml
from lightning.pytorch.callbacks import EarlyStopping, ModelCheckpoint
from lightning.pytorch.loggers import CSVLogger
from lightning.pytorch.strategies import DDPStrategy

from ..checkpoint import load_model, read_checkpoint
from ..config import DEFAULTS, ConfigError
from ..config import protocol as run_protocol
from ..config.settings import config_changes
from .data import TrajectoryDataModule
from .module import TrajectoryModule
from .threads import RECHECK_S, resolve_threads


def build_module(config: dict) -> TrajectoryModule:
    """The training module of ``config``, its model's weights those of ``model.init_from`` where given."""
    module = TrajectoryModule(
        config["model"]["name"],
        config["model"]["config"],
        protocol=config["protocol"] or run_protocol(config).name,
        graph=config["graph"],
        run_config=config,
        **config["optim"],
    )
    start = config["model"].get("init_from")
    if start:
        model, h = load_model(start)
        if h["model"] != config["model"]["name"]:
            raise ValueError(f"model.init_from {start!r} holds a {h['model']!r} model, not {config['model']['name']!r}")
        try:
            module.model.load_state_dict(model.state_dict())
        except RuntimeError as error:
            raise ValueError(f"model.init_from {start!r}: its weights do not fit this model.config ({error})") from None
    return module


def _strategy(trainer: dict, accelerator: str):
    if trainer["devices"] == 1 and trainer["num_nodes"] == 1:
        return "auto"
    cuda = accelerator == "gpu" or (accelerator == "auto" and torch.cuda.is_available())
    return DDPStrategy(process_group_backend="nccl" if cuda else "gloo")


class CPUThreads(L.Callback):
    """Every training process's intra-op threads as ``trainer.threads`` says (:mod:`.threads`; auto: decided
    again at every epoch and, within one, every :data:`~.threads.RECHECK_S` seconds of training, so a job started
    beside this one takes its cores back, and they return when it ends), restored at teardown."""

    def __init__(self, threads: int | None):
        self.threads, self.previous, self.decided = threads, None, 0.0

    def _apply(self, trainer) -> None:
        processes = trainer.world_size // max(1, trainer.num_nodes)
        torch.set_num_threads(resolve_threads(self.threads, processes))
        self.decided = time.monotonic()

    def setup(self, trainer, pl_module, stage):
        self.previous = torch.get_num_threads()
        self._apply(trainer)

    def on_train_epoch_start(self, trainer, pl_module):
        if self.threads is None:
            self._apply(trainer)

    def on_train_batch_start(self, trainer, pl_module, batch, batch_idx):
        if self.threads is None and time.monotonic() - self.decided >= RECHECK_S:
            self._apply(trainer)

    def teardown(self, trainer, pl_module, stage):
        if self.previous is not None:
            torch.set_num_threads(self.previous)


class WallClock(L.Callback):
    """Logs ``minutes``, the run's training time so far (validation included, the time before a resume too), at
    every validation: the learning curve against time."""

    def __init__(self):
        self.before, self.start = 0.0, None

    def on_train_start(self, trainer, pl_module):
        self.start = time.perf_counter()

    def on_train_end(self, trainer, pl_module):
        self.before, self.start = 60 * self.minutes(), None

    def minutes(self) -> float:
        return (self.before + (time.perf_counter() - self.start if self.start is not None else 0.0)) / 60

    def on_validation_epoch_end(self, trainer, pl_module):
        if not trainer.sanity_checking:
            pl_module.log("minutes", self.minutes(), sync_dist=False)

    def state_dict(self) -> dict:
        return {"minutes": self.minutes()}

    def load_state_dict(self, state: dict) -> None:
        self.before = 60 * state["minutes"]


class GammaGradients(L.Callback):
    """Logs, on the first training batch of every epoch, the norm of each loss term's gradient on the learned
    graph's threshold gamma (``gamma_grad_trajectory``, ``gamma_grad_regime``, ``gamma_grad_interaction``: the
    model's ``gamma_gradients``), for models that have one."""

    def on_train_batch_start(self, trainer, pl_module, batch, batch_idx):
        measure = getattr(pl_module.model, "gamma_gradients", None)
        if batch_idx == 0 and measure is not None:
            with torch.enable_grad():
                norms = measure(batch)
            if norms:
                pl_module.log_dict({f"gamma_grad_{name}": value for name, value in norms.items()},
                                   on_step=False, on_epoch=True, batch_size=batch.num_graphs)  # fmt: skip


@contextmanager
def _lightning_quiet(quiet: bool):
    """While ``quiet``: Lightning's start-up messages (devices, tips) at warning level, its warnings ignored."""
    loggers = [logging.getLogger(name) for name in ("lightning.pytorch", "lightning.fabric")]
    levels = [logger.level for logger in loggers]
    with warnings.catch_warnings():
        if quiet:
            warnings.filterwarnings("ignore", module="lightning")
            for logger in loggers:
                logger.setLevel(logging.WARNING)
        try:
            yield
        finally:
            for logger, level in zip(loggers, levels):
                logger.setLevel(level)


def _loggers(out: Path, tensorboard: bool) -> list:
    """The CSV log (the learning curves read it) and, with ``trainer.tensorboard``, a TensorBoard one beside it."""
    loggers = [CSVLogger(str(out), name="logs")]
    if tensorboard:
        from lightning.pytorch.loggers import TensorBoardLogger

        try:
            loggers.append(TensorBoardLogger(str(out), name="tensorboard"))
        except ModuleNotFoundError as error:  # Lightning's message names no extra
            raise ModuleNotFoundError("trainer.tensorboard needs tensorboard", name="tensorboard") from error
    return loggers


def build_trainer(config: dict, out: Path, quiet: bool = False) -> L.Trainer:
    t = config["trainer"]
    passed = {k: v for k, v in t.items() if k not in DEFAULTS["trainer"]}  # Lightning arguments passed through
    return L.Trainer(
        default_root_dir=str(out),
        max_epochs=t["max_epochs"],
        max_time=t["max_time"],
        accelerator=t["accelerator"],
        devices=t["devices"],
        num_nodes=t["num_nodes"],
        strategy=_strategy(t, t["accelerator"]),
        gradient_clip_val=t["gradient_clip_val"],
        precision=t["precision"],
        deterministic=True,
        use_distributed_sampler=False,
        limit_train_batches=t["limit_train_batches"],
        limit_val_batches=t["limit_val_batches"],
        num_sanity_val_steps=0,
        enable_progress_bar=t["progress_bar"],
        enable_model_summary=not quiet,
        logger=_loggers(out, t["tensorboard"]),
        callbacks=[
            ModelCheckpoint(dirpath=str(out / "checkpoints"), filename="best", monitor="val_loss", save_last=True),
            EarlyStopping(monitor="val_loss", patience=t["patience"]),
            WallClock(),
            CPUThreads(t["threads"]),
            GammaGradients(),
        ],
        **passed,
    )


def _check_resume(config: dict, out: Path, last: Path, force: bool) -> None:
    """A run resumes only under its own settings (:func:`~swift_pyg.config.settings.config_changes`: anything but
    the caps, the cache folder and how it is shown), unless ``force``; its checkpoint must be readable."""
    changed = config_changes(config, out)
    if changed and not force:
        raise ConfigError(
            f"--resume: the run in {out} was trained with other settings than these: {', '.join(changed)} "
            "(only the caps trainer.max_epochs and trainer.max_time may change; --force resumes anyway)"
        )
    read_checkpoint(last)  # a truncated or foreign last.ckpt is an error naming it, before training starts


def train(config: dict, out: str | Path, resume: bool = False, quiet: bool = False, force: bool = False) -> dict:
    """Train the configured model (``config`` from :func:`~.config.load_config`) into ``out``.

    ``out`` receives ``config.yaml``, ``checkpoints/last.ckpt`` (every epoch end: model, optimizer,
    scheduler, loops, callbacks, hyper-parameters) and ``best.ckpt``, ``logs/`` (CSV) and ``test.json``.
    ``resume`` continues from ``checkpoints/last.ckpt``: epoch-end checkpoints and per-epoch data order
    make the resumed run end with the weights of an uninterrupted one, wherever it was killed; a changed setting
    other than the caps is an error naming it (``force``: resume anyway). ``quiet``:
    progress bars only, without Lightning's start-up messages and model summary.
    """
    out = Path(out)
    last = out / "checkpoints" / "last.ckpt"
    if resume and not last.is_file():
        raise FileNotFoundError(f"--resume: no checkpoint at {last}")
    if not resume and last.is_file():
        raise FileExistsError(f"{out} already holds a run ({last}); pass --resume to continue it or use another --out")
    if resume:
        _check_resume(config, out, last, force)
    L.seed_everything(config["seed"], workers=True, verbose=False)
    datamodule = TrajectoryDataModule(config)
    module = build_module(config)
    with _lightning_quiet(quiet):
        trainer = build_trainer(config, out, quiet)
        if trainer.is_global_zero:
            out.mkdir(parents=True, exist_ok=True)
            (out / "config.yaml").write_text(yaml.safe_dump(config, sort_keys=False))
        trainer.fit(module, datamodule=datamodule, ckpt_path=str(last) if resume else None, weights_only=True)
        results = trainer.test(module, datamodule=datamodule, ckpt_path=None, verbose=False)
    summary = {
        "epochs": trainer.current_epoch,
        "minutes": next(c for c in trainer.callbacks if isinstance(c, WallClock)).minutes(),
        "global_step": trainer.global_step,
        "checkpoint": str(last.absolute()),  # where the run was: runs.config_changes reads it
        "test": results[0] if results else {},
    }
    if trainer.is_global_zero:
        (out / "test.json").write_text(json.dumps(summary, indent=2))
    return summary
