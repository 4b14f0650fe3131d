r"""The optimal-velocity model (Bando et al. 1995) and its linear stability (the paper's Theorem 2).

.. math:: \ddot x_n = a\,[V(s_n) - \dot x_n], \qquad s_n = x_{n+1} - x_n .

Around the homogeneous state of spacing :math:`s_0` a Fourier mode of wavenumber k grows at
:math:`\lambda_\pm(k) = -a/2 \pm \sqrt{a^2/4 + a V'(s_0) (e^{ik} - 1)}` (eq. R); the flow is linearly
stable iff :math:`V'(s_0) < a/2`, and for long waves
:math:`\Re\lambda_+(k) = V'(s_0)\,(V'(s_0)/a - 1/2)\,k^2 + O(k^4)`.

Every function accepts numpy arrays and torch tensors (and returns the same kind).
"""

from __future__ import annotations

import dataclasses
import json
import warnings
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import torch


def _lib(x):
    return torch if isinstance(x, torch.Tensor) else np


#: The most negative optimal velocity at zero gap (m/s) that :meth:`OptimalVelocityModel.physical_problems` lets
#: pass: a standstill, within the margin of a fitted tanh (Helbing and Tilch's fit gives -0.5 m/s).
STANDSTILL_TOLERANCE = 1.0


@dataclass(frozen=True)
class OptimalVelocityModel:
    r"""OVM with the optimal velocity of Helbing & Tilch (1998):

    .. math:: V(s) = V_1 + V_2 \tanh\big(C_1 (s - l) - C_2\big),

    spacing s front to front (m). Defaults: their fit to empirical car-following data,
    :math:`V_1 = 6.75` m/s, :math:`V_2 = 7.91` m/s, :math:`C_1 = 0.13` m⁻¹, :math:`C_2 = 1.57`,
    :math:`l = 5` m, and the sensitivity :math:`a = 0.85` s⁻¹ they report for the OVM. With these,
    :math:`V' \le V_2 C_1 = 1.03` s⁻¹ peaks at :math:`s^* = l + C_2 / C_1 \approx 17` m, and the flow is
    unstable for spacings between 9.3 and 24.8 m (:meth:`unstable_band`). :meth:`highway` gives a calibration
    with a highway free speed.
    """

    v1: float = 6.75
    v2: float = 7.91
    c1: float = 0.13
    c2: float = 1.57
    length: float = 5.0
    a: float = 0.85

    @classmethod
    def highway(cls, free_speed: float = 30.0, peak_spacing: float = 40.0, width: float = 12.0, a: float = 1.0):
        """A highway calibration of the same tanh form: V(0) ~ 0, V(inf) = ``free_speed``, the slope peaking
        at ``peak_spacing`` (m) over a ``width`` (m)."""
        c1 = 1.0 / width
        c2 = c1 * (peak_spacing - 5.0)
        half = free_speed / (1.0 + np.tanh(c2))  # V1 = V2 so that V(inf) = V1 + V2 = free speed
        return cls(v1=half * np.tanh(c2), v2=half, c1=c1, c2=c2, length=5.0, a=a)

    @classmethod
    def fit(cls, spacing, speed, acceleration, length: float = 5.0, a_bounds=(0.05, 5.0), max_samples: int = 50_000,
            seed: int = 0, strict: bool = True) -> OptimalVelocityModel:  # fmt: skip
        r"""Least-squares calibration of :math:`a` and :math:`V` to car-following observations,
        :math:`\ddot x = a\,(V(s) - \dot x)` (spacing ``s`` front to front in m, speed in m/s, acceleration in
        m/s²; 1-D arrays of one length, NaN-free).

        For fixed :math:`C_1, C_2` the model is linear in :math:`(a V_1, a V_2, a)` and solved exactly; the
        two are found on a grid, refined twice around the best cell; a sensitivity outside ``a_bounds`` (1/s)
        is held at the bound and V refitted for it (on real data an unbounded fit can drift to a ~ 0).
        :math:`l` stays ``length``: only :math:`C_1 l + C_2` is identifiable with :math:`C_2`. Up to
        ``max_samples`` observations are used (a seeded subsample).

        A fit that is not a car-following law (:meth:`physical_problems`, or the sensitivity held at a bound of
        ``a_bounds``) is an error naming what failed; with ``strict=False`` it is returned with a warning
        naming the same."""
        s, v, acc = (np.asarray(t, dtype=np.float64).ravel() for t in (spacing, speed, acceleration))
        if not (len(s) == len(v) == len(acc)) or len(s) < 10:
            raise ValueError(f"OptimalVelocityModel.fit needs >= 10 observations of equal length, got "
                             f"{len(s)}, {len(v)}, {len(acc)}")  # fmt: skip
        if not (np.isfinite(s).all() and np.isfinite(v).all() and np.isfinite(acc).all()):
            raise ValueError("OptimalVelocityModel.fit: the observations hold NaN or inf")
        if len(s) > max_samples:
            keep = np.random.default_rng(seed).choice(len(s), max_samples, replace=False)
            s, v, acc = s[keep], v[keep], acc[keep]

        def solve(c1: np.ndarray, c2: np.ndarray):
            """Residual and coefficients (a V1, a V2, a) for every pair of the grids ``c1 [G]``, ``c2 [G]``."""
            t = np.tanh(c1[:, None] * (s - length)[None] - c2[:, None])  # [G, n]
            X = np.stack((np.ones_like(t), t, -np.broadcast_to(v, t.shape)), -1)  # [G, n, 3]
            gram, moment = np.einsum("gni,gnj->gij", X, X), np.einsum("gni,n->gi", X, acc)
            coef = np.linalg.solve(gram + 1e-9 * np.eye(3), moment[..., None])[..., 0]  # [G, 3]
            # Where the sensitivity leaves a_bounds: a at the bound, V1, V2 by least squares for that a.
            a = np.clip(coef[:, 2], *a_bounds)
            out = a != coef[:, 2]
            if out.any():
                target = acc[None] + a[out, None] * v[None]  # a (V1 + V2 t) = acc + a v
                Z = X[out, :, :2] * a[out, None, None]
                zz, zy = np.einsum("gni,gnj->gij", Z, Z), np.einsum("gni,gn->gi", Z, target)
                coef[out, :2] = np.linalg.solve(zz + 1e-9 * np.eye(2), zy[..., None])[..., 0] * a[out, None]
                coef[out, 2] = a[out]
            return ((np.einsum("gni,gi->gn", X, coef) - acc) ** 2).mean(-1), coef

        c1_axis, c2_axis = np.geomspace(0.01, 1.0, 30), np.linspace(-3.0, 8.0, 34)
        for _ in range(3):
            c1, c2 = (g.ravel() for g in np.meshgrid(c1_axis, c2_axis, indexing="ij"))
            best = min((solve(c1[i : i + 64], c2[i : i + 64]) + (i,) for i in range(0, len(c1), 64)),
                       key=lambda r: r[0].min())  # fmt: skip
            k = best[2] + int(best[0].argmin())
            coef = best[1][int(best[0].argmin())]
            step1, step2 = np.log(c1_axis[1] / c1_axis[0]), c2_axis[1] - c2_axis[0]
            c1_axis = c1[k] * np.exp(np.linspace(-step1, step1, 9))
            c2_axis = c2[k] + np.linspace(-step2, step2, 9)
        a = coef[2]
        fitted = cls(v1=coef[0] / a, v2=coef[1] / a, c1=float(c1[k]), c2=float(c2[k]), length=length, a=float(a))
        problems = fitted.physical_problems()
        if a in a_bounds:
            problems.insert(0, f"the sensitivity a is held at its bound {a:g} 1/s of a_bounds={tuple(a_bounds)}")
        if problems:
            message = f"OptimalVelocityModel.fit on {len(s)} observations is not physical: " + "; ".join(problems)
            if strict:
                raise ValueError(message + " (strict=False returns it anyway)")
            warnings.warn(message, stacklevel=2)
        return fitted

    def physical_problems(self) -> list[str]:
        """What makes this model no car-following law, each in words (empty for a physical one): V not
        increasing with the spacing, V' peaking at a spacing below the car length (a negative gap), or V at zero
        gap below -:data:`STANDSTILL_TOLERANCE` (driving backwards at standstill)."""
        problems = []
        if self.v2 * self.c1 <= 0:
            problems.append(f"V does not increase with the spacing (V2 C1 = {self.v2 * self.c1:.3g} m/s per m)")
        if self.peak_spacing < self.length:
            problems.append(f"V' peaks at {self.peak_spacing:.1f} m, below the car length {self.length:g} m")
        standstill = float(self.V(self.length))
        if standstill < -STANDSTILL_TOLERANCE:
            problems.append(f"V at zero gap is {standstill:.1f} m/s (below -{STANDSTILL_TOLERANCE:g})")
        return problems

    @classmethod
    def named(cls, ovm: str | dict | OptimalVelocityModel) -> OptimalVelocityModel:
        """A regime OVM by name (:data:`REGIME_OVMS`: ``helbing_tilch``, the defaults, urban; ``highway``:
        :meth:`highway`), a mapping of the fields (e.g. a fit's), or the path of a JSON file of them."""
        if isinstance(ovm, cls):
            return ovm
        if isinstance(ovm, dict):
            return cls(**ovm)
        if ovm in REGIME_OVMS:
            return REGIME_OVMS[ovm]()
        path = Path(ovm)
        if path.suffix == ".json" and path.is_file():
            return cls(**json.loads(path.read_text()))
        raise ValueError(f"unknown regime OVM {ovm!r}: one of {sorted(REGIME_OVMS)}, a mapping of "
                         f"{[f.name for f in dataclasses.fields(cls)]} or a .json file of them")  # fmt: skip

    @property
    def free_speed(self) -> float:
        return self.v1 + self.v2

    @property
    def peak_spacing(self) -> float:
        """Spacing where V' is largest (m)."""
        return self.length + self.c2 / self.c1

    def V(self, s):
        """Optimal velocity (m/s) at spacing ``s`` (m)."""
        return self.v1 + self.v2 * _lib(s).tanh(self.c1 * (s - self.length) - self.c2)

    def dV(self, s):
        """V'(s) (1/s)."""
        lib = _lib(s)
        return self.v2 * self.c1 / lib.cosh(self.c1 * (s - self.length) - self.c2) ** 2

    def is_stable(self, s0, a: float | None = None):
        """Linear stability of homogeneous flow at spacing ``s0``: V'(s0) < a/2 (Theorem 2)."""
        return self.dV(s0) < (self.a if a is None else a) / 2

    def growth_rate(self, k, s0, a: float | None = None):
        r""":math:`\Re \lambda_+(k)` of eq. (star) for wavenumbers ``k`` in [-pi, pi] (broadcast with ``s0``)."""
        a = self.a if a is None else a
        lib = _lib(k) if isinstance(k, torch.Tensor) else _lib(s0)
        k = lib.asarray(k) if lib is np else torch.as_tensor(k, dtype=torch.float64)
        d = self.dV(s0)
        u = a * a / 4 - a * d * (1 - lib.cos(k))
        v = a * d * lib.sin(k)
        return -a / 2 + lib.sqrt((lib.sqrt(u * u + v * v) + u) / 2)

    def long_wave_coefficient(self, s0, a: float | None = None):
        r"""The :math:`k^2` coefficient :math:`V'(V'/a - 1/2)` of :math:`\Re\lambda_+` for long waves."""
        a = self.a if a is None else a
        d = self.dV(s0)
        return d * (d / a - 0.5)

    def unstable_band(self, a: float | None = None) -> tuple[float, float]:
        """Spacings (m) between which V'(s) >= a/2, or (nan, nan) if the flow is stable everywhere."""
        a = self.a if a is None else a
        ratio = a / 2 / (self.v2 * self.c1)
        if ratio >= 1:
            return float("nan"), float("nan")
        half_width = np.arccosh(1 / np.sqrt(ratio)) / self.c1
        return self.peak_spacing - half_width, self.peak_spacing + half_width


#: The regime OVMs a configuration can name (``regimes.ovm``).
REGIME_OVMS = {"helbing_tilch": OptimalVelocityModel, "highway": OptimalVelocityModel.highway}
