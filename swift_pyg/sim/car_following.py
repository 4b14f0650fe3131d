"""Car-following models, vectorized over vehicles: accelerations from speed, gap and leader speed.

Both models read per-driver parameters from a dict of arrays indexed by the subject vehicles, so that
heterogeneous drivers and the "what if" evaluations of lane changing share one code path. :func:`idm`,
:func:`optimal_velocity` and :func:`ovm` take numpy arrays or torch tensors (and return the same kind): the
simulator steps with numpy, the calibration (:mod:`.calibration`) fits them with torch.
"""

from __future__ import annotations

import numpy as np
import torch

MAX_DECELERATION = 9.0  # m/s^2, physical braking limit applied to every model
#: The per-driver parameters of each model, in the order the calibration stores them.
PARAMETERS = {"idm": ("v0", "T", "a", "b", "s0"), "ovm": ("v0", "kappa", "s_c", "width")}


def _lib(x):
    return torch if isinstance(x, torch.Tensor) else np


def _at_least(x, low: float):
    return x.clamp(min=low) if isinstance(x, torch.Tensor) else np.maximum(x, low)


def desired_gap(v, approach, p):
    r"""The IDM's desired gap :math:`s^*(v, \Delta v) = s_0 + \max\big(0, v T + v \Delta v / (2 \sqrt{a b})\big)`
    at speed ``v`` and approach rate ``approach`` (own speed less the leader's), per-driver ``p`` keys
    ``T, a, b, s0``."""
    xp = _lib(v)
    return p["s0"] + _at_least(v * p["T"] + v * approach / (2.0 * xp.sqrt(p["a"] * p["b"])), 0.0)


def idm(v, gap, v_lead, p):
    r"""Intelligent Driver Model (Treiber, Hennecke & Helbing 2000).

    .. math::
        \dot v = a \Big[1 - (v / v_0)^4 - \big(s^*(v, \Delta v) / s\big)^2\Big], \quad
        s^* = s_0 + \max\big(0, v T + v \Delta v / (2 \sqrt{a b})\big),

    with gap s, approach rate :math:`\Delta v = v - v_\text{lead}` and per-driver ``p`` keys
    ``v0, T, a, b, s0``. ``gap`` and ``v_lead`` with one more (trailing) axis than ``v`` are the ``J`` vehicles
    ahead: the interaction term is then :func:`anticipated_interaction` (the human driver model's spatial
    anticipation), which for ``J = 1`` is the IDM's.
    """
    if gap.ndim == v.ndim + 1:
        column = {k: x[..., None] for k, x in p.items()}
        interaction = anticipated_interaction(v[..., None], gap, v[..., None] - v_lead, column)
        return p["a"] * (1.0 - (v / p["v0"]) ** 4 - interaction)
    s_star = desired_gap(v, v - v_lead, p)
    return p["a"] * (1.0 - (v / p["v0"]) ** 4 - (s_star / _at_least(gap, 0.1)) ** 2)


def anticipated_interaction(v, gaps, approach, p):
    r"""The human driver model's interaction term over the ``J`` vehicles ahead (Treiber, Kesting & Helbing 2006):

    .. math:: \frac{\sum_j \big(s^*(v, \Delta v_j) / s_j\big)^2}{\sum_j 1 / j^2}

    over the leaders present (``gaps [..., J]`` finite; inf where there is no j-th leader), so that a platoon of
    equal gaps (:math:`s_j = j s`) keeps the IDM's equilibrium and one leader is the IDM's term; ``approach
    [..., J]``: own speed less each leader's, ``v`` and ``p`` broadcasting against them."""
    xp = _lib(gaps)
    present = xp.isfinite(gaps)
    gaps = xp.where(present, gaps, xp.ones_like(gaps))
    approach = xp.where(present, approach, xp.zeros_like(approach))
    terms = xp.where(present, (desired_gap(v, approach, p) / _at_least(gaps, 0.1)) ** 2, xp.zeros_like(gaps))
    j = xp.arange(1, gaps.shape[-1] + 1, dtype=gaps.dtype) if xp is torch else np.arange(1, gaps.shape[-1] + 1)
    weight = xp.where(present, 1.0 / j**2, xp.zeros_like(gaps)).sum(-1)
    return terms.sum(-1) / _at_least(weight, 1.0)


def optimal_velocity(gap, v0, s_c, width):
    r"""Optimal velocity of Bando et al. (1995), scaled so that V(0) = 0 and V(inf) = v0:

    .. math:: V(s) = v_0 \, \frac{\tanh((s - s_c)/w) + \tanh(s_c / w)}{1 + \tanh(s_c / w)}.
    """
    xp = _lib(gap)
    return v0 * (xp.tanh((gap - s_c) / width) + xp.tanh(s_c / width)) / (1.0 + xp.tanh(s_c / width))


def ovm(v, gap, v_lead, p):
    r"""Optimal-velocity model :math:`\dot v = \kappa\,(V(s) - v)` with per-driver ``p`` keys
    ``v0, kappa, s_c, width`` (see :func:`optimal_velocity`). ``v_lead`` is unused by the model."""
    return p["kappa"] * (optimal_velocity(gap, p["v0"], p["s_c"], p["width"]) - v)


MODELS = {"idm": idm, "ovm": ovm}


def acceleration(model: str, v, gap, v_lead, params: dict, subject):
    """Acceleration of the ``subject`` vehicles (indices into the per-driver ``params`` arrays)."""
    p = {k: value[subject] for k, value in params.items()}
    return np.maximum(MODELS[model](v, gap, v_lead, p), -MAX_DECELERATION)
