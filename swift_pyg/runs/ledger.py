"""Runs trained to convergence under caps, resumed where interrupted and skipped where finished: the machinery
of the experiments (:mod:`swift_pyg.experiments`).

A run is a folder (:func:`swift_pyg.train.train`'s layout, read by :mod:`.folders`). It is finished when it holds
``test.json``; an interrupted one resumes from ``checkpoints/last.ckpt``. Its evaluations are kept beside it, so a
table over many runs is built over several sittings and rebuilt without training.
"""

from __future__ import annotations

import json
import shutil
from pathlib import Path

from ..checkpoint import best_checkpoint, load_model
from ..config import protocol
from ..config.settings import config_changes
from ..models.registry import WITHOUT_WEIGHTS, build_model
from ..train.fit import train
from .folders import cap_raised, learning_curve, stopped_by


def has_weights(config: dict) -> bool:
    """Whether the model of ``config`` has parameters to train (not one of
    :data:`~swift_pyg.models.registry.WITHOUT_WEIGHTS`)."""
    return config["model"]["name"] not in WITHOUT_WEIGHTS


def is_finished(config: dict, run: str | Path) -> bool:
    """Whether ``run`` needs no (more) training: the model has no parameters, or the run holds ``test.json``
    and ``config`` does not raise the cap it stopped at (:func:`cap_raised`). A folder holding a run of other
    settings (:func:`config_changes`) is an error, whether finished or not."""
    if not has_weights(config):
        return True
    changed = config_changes(config, run)
    if changed:
        raise ValueError(
            f"{Path(run) / 'config.yaml'} holds a run of other settings ({', '.join(changed)}): move it away or "
            "train into another folder"
        )
    return (Path(run) / "test.json").is_file() and not cap_raised(config, run)


def fit_run(config: dict, run: str | Path, name: str = "", log=print) -> tuple[dict, list[dict]]:
    """Train ``config`` into the folder ``run`` unless it is finished: resuming an interrupted run, and training
    on a finished one whose cap ``config`` raises (from its last checkpoint, under the new caps; the
    evaluations kept beside it, ``result.json`` and ``eval/``, go). Returns ``(summary, curve)``: the run's
    ``test.json`` (epochs, minutes, test metrics) and its :func:`learning_curve`; :func:`run_model` loads its
    weights. A folder holding a run of other settings is an error (:func:`is_finished`). A model without
    parameters (:func:`has_weights`) is not trained: zero epochs and minutes."""
    run = Path(run)
    if not has_weights(config):
        return {"epochs": 0, "minutes": 0.0}, []
    if not is_finished(config, run):
        if (run / "test.json").is_file():  # stopped at a cap now higher: from here on, an interruption resumes
            log(f"{name or run.name}: {stopped_by(run)} raised, training on in {run}")
            (run / "test.json").unlink()
            (run / "result.json").unlink(missing_ok=True)  # evaluations of the weights before
            shutil.rmtree(run / "eval", ignore_errors=True)
        resume = (run / "checkpoints" / "last.ckpt").is_file()
        log(f"{name or run.name}: {'resuming' if resume else 'training'} in {run}")
        train(config, run, resume=resume, quiet=True)
    return json.loads((run / "test.json").read_text()), learning_curve(run)


def run_model(config: dict, run: str | Path):
    """The model of the run ``config`` trained in ``run`` (its best checkpoint); a model without weights
    (:func:`has_weights`) built. Only evaluating needs it: the results kept beside a run rebuild a table without the
    checkpoints, which stay out of git."""
    if not has_weights(config):
        return build_model(config["model"]["name"], config["model"].get("config") or {}, protocol(config))
    return load_model(best_checkpoint(run))[0]
