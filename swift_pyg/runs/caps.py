"""The caps every run of a table shares (early stopping, an epoch cap, a wall-clock cap), and the ``--quick``
settings that run the same code on a little data in seconds."""

from __future__ import annotations

from ..config import max_time

#: A small SWIFT for ``--quick`` runs (the same code on a little data).
QUICK_SWIFT = (
    "model.config.architecture.hidden=8",
    "model.config.architecture.modes=2",
    "model.config.architecture.heads=2",
)
#: The simulators' data at ``--quick``: a quarter of a simulated minute per regime, a window every 2 s, the default
#: drivers (the calibrated ones simulate slower; the runs' plumbing is under test, not the drivers).
QUICK_SIM = ("data.options.minutes=0.25", "data.window.stride_sec=2.0", "data.options.drivers=null")


#: The caps of every run of a table (the defaults of :func:`add_cap_arguments`); ``--quick`` runs replace the
#: first two by :data:`QUICK_CAPS` and see only the first ``QUICK_BATCHES`` batches of ``QUICK_BATCH_SIZE`` scenes
#: in each epoch: they test the plumbing in seconds, the full runs are the measurements.
CAPS = {"max_minutes": 60.0, "max_epochs": 60, "patience": 6}
QUICK_CAPS = {"max_minutes": 1.0, "max_epochs": 2}
QUICK_BATCHES = {"limit_train_batches": 4, "limit_val_batches": 2}
QUICK_BATCH_SIZE = 8


def caps(
    max_minutes: float = CAPS["max_minutes"],
    max_epochs: int = CAPS["max_epochs"],
    patience: int = CAPS["patience"],
    quick: bool = False,
) -> list[str]:
    """The overrides every run of a table shares: early stopping on ``val_loss`` after ``patience`` validations
    without improvement, an epoch cap, a wall-clock cap (:data:`QUICK_CAPS`, :data:`QUICK_BATCHES` and
    :data:`QUICK_BATCH_SIZE` where ``quick``) and the ``plateau`` schedule (it needs no known end)."""
    if quick:
        max_minutes, max_epochs = QUICK_CAPS["max_minutes"], QUICK_CAPS["max_epochs"]
    quick_batches = [*(f"trainer.{k}={v}" for k, v in QUICK_BATCHES.items()), f"data.batch_size={QUICK_BATCH_SIZE}"]
    quick_batches = quick_batches if quick else []
    return [
        f"trainer.max_epochs={max_epochs}",
        f"trainer.max_time={max_time(max_minutes)}",
        f"trainer.patience={patience}",
        "optim.schedule=plateau",
        *quick_batches,
    ]


def add_cap_arguments(p):
    """``--max-minutes``, ``--max-epochs`` and ``--patience`` (:data:`CAPS`) on the argparse parser ``p``."""
    p.add_argument("--max-minutes", type=float, default=CAPS["max_minutes"], help="wall-clock cap per run")
    p.add_argument("--max-epochs", type=int, default=CAPS["max_epochs"], help="epoch cap per run")
    p.add_argument("--patience", type=int, default=CAPS["patience"],
                   help="early stopping: validations without improvement")  # fmt: skip
