"""Evaluation protocols: sampling, history, horizon, the reported metrics, and the trajectory loss they select.

One :class:`Protocol` is what the datasets' windows, the metrics, the Lightning module, ``evaluate``, the
configurations (``protocol:``) and SWIFT's trajectory loss read. Two ship as the paper uses them:

* ``highway`` (NGSIM, highD, MoCAD-style data): 5 Hz, 3 s of history, 5 s of future, RMSE of the most
  probable mode at 1..5 s, minADE / minFDE over all K modes; loss :math:`L_{MSE} + L_{NLL}`, weights
  (1.0, 0.5, 0.5).
* ``nuscenes``: 2 Hz, 2 s of history, 6 s of future, minADE_5, minADE_1 and minFDE_1; loss
  :math:`L_{ADE} + L_{NLL}`, weights (1.0, 0.3, 0.3).

A third follows the INTERACTION dataset's prediction challenge (not used in the paper):

* ``interaction``: 10 Hz, 1 s of history, 3 s of future, RMSE of the most probable mode at 1..3 s, minADE /
  minFDE over all K modes (K = 6 by default, the challenge's); loss :math:`L_{ADE} + L_{NLL}`, weights
  (1.0, 0.3, 0.3).
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

from .metrics import horizon_indices

#: The trajectory losses a protocol can select (see :func:`swift_pyg.losses.trajectory_loss`).
TRAJECTORY_LOSSES = ("mse", "ade")


@dataclass(frozen=True)
class Protocol:
    """An evaluation protocol.

    Args:
        name: its name in configurations.
        hz, hist_sec, fut_sec: sampling rate (Hz), history and future (s).
        rmse_horizons: horizons (s) at which RMSE of the most probable mode is reported.
        ade_k, fde_k: the k of each reported minADE_k / minFDE_k (``None``: all K modes).
        loss: ``mse`` (L_MSE of the most probable mode) or ``ade`` (L_ADE), each plus L_NLL.
        loss_weights: the paper's (lambda_a, lambda_b, lambda_c).
    """

    name: str
    hz: float
    hist_sec: float
    fut_sec: float
    rmse_horizons: tuple
    ade_k: tuple
    fde_k: tuple
    loss: str
    loss_weights: tuple

    def __post_init__(self):
        if self.loss not in TRAJECTORY_LOSSES:
            raise ValueError(f"Protocol.loss must be one of {TRAJECTORY_LOSSES}, got {self.loss!r}")
        if max(self.rmse_horizons, default=0) > self.fut_sec:
            raise ValueError(
                f"Protocol {self.name!r}: RMSE horizons {self.rmse_horizons} beyond the future ({self.fut_sec} s)"
            )

    @property
    def hist_steps(self) -> int:
        return int(round(self.hist_sec * self.hz))

    @property
    def fut_steps(self) -> int:
        return int(round(self.fut_sec * self.hz))

    @property
    def dt(self) -> float:
        return 1.0 / self.hz

    def rmse_indices(self) -> list[int]:
        """Future-step indices of :attr:`rmse_horizons`."""
        return horizon_indices(self.rmse_horizons, self.hz)

    def replace(self, **changes) -> Protocol:
        return dataclasses.replace(self, **changes)


HIGHWAY = Protocol(
    "highway",
    hz=5.0,
    hist_sec=3.0,
    fut_sec=5.0,
    rmse_horizons=(1, 2, 3, 4, 5),
    ade_k=(None,),
    fde_k=(None,),
    loss="mse",
    loss_weights=(1.0, 0.5, 0.5),
)
NUSCENES = Protocol(
    "nuscenes",
    hz=2.0,
    hist_sec=2.0,
    fut_sec=6.0,
    rmse_horizons=(),
    ade_k=(5, 1),
    fde_k=(1,),
    loss="ade",
    loss_weights=(1.0, 0.3, 0.3),
)
INTERACTION = Protocol(
    "interaction",
    hz=10.0,
    hist_sec=1.0,
    fut_sec=3.0,
    rmse_horizons=(1, 2, 3),
    ade_k=(None,),
    fde_k=(None,),
    loss="ade",
    loss_weights=(1.0, 0.3, 0.3),
)
PROTOCOLS = {p.name: p for p in (HIGHWAY, NUSCENES, INTERACTION)}


def get_protocol(name: str | Protocol) -> Protocol:
    """The protocol of that name (a :class:`Protocol` passes through)."""
    if isinstance(name, Protocol):
        return name
    if name not in PROTOCOLS:
        raise ValueError(f"unknown protocol {name!r}; one of {sorted(PROTOCOLS)}")
    return PROTOCOLS[name]


def resolve_protocol(value: str | dict | Protocol) -> Protocol:
    """A protocol from a configuration: a name, or a mapping of ``name`` and the fields to change (``{name:
    highway, fut_sec: 3}``; RMSE horizons beyond a shortened future are dropped unless given)."""
    if not isinstance(value, dict):
        return get_protocol(value)
    changes = dict(value)
    if "name" not in changes:
        raise ValueError(f"a protocol mapping needs 'name' (one of {sorted(PROTOCOLS)}), got {value}")
    base = get_protocol(changes.pop("name"))
    unknown = sorted(set(changes) - {f.name for f in dataclasses.fields(Protocol)} | {"loss"} & set(changes))
    if unknown:
        raise ValueError(
            f"a protocol mapping cannot set {unknown}: it changes fields of Protocol other than name and "
            "loss (the loss comes with the name)"
        )
    fut = changes.get("fut_sec", base.fut_sec)
    changes.setdefault("rmse_horizons", tuple(h for h in base.rmse_horizons if h <= fut))
    for key in ("rmse_horizons", "ade_k", "fde_k", "loss_weights"):
        if key in changes:
            changes[key] = tuple(changes[key])
    return base.replace(**changes)


def metric_name(kind: str, k: int | None) -> str:
    """``min_ade`` / ``min_fde`` for all modes, ``min_ade_5`` for k = 5."""
    return kind if k is None else f"{kind}_{k}"
