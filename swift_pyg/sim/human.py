r"""Human drivers: the human driver model (HDM) of Treiber, Kesting & Helbing (2006), "Delays, inaccuracies and
anticipation in microscopic traffic models", on top of the IDM, with drivers that also drift over time.

A human driver, unlike the IDM's, reacts late, misjudges, looks further ahead than one car, and is not the same
driver all the time. Per driver :math:`\alpha` and step (:class:`HumanDriving` holds the settings):

* **reaction time** :math:`T'_\alpha` (drawn per driver from ``reaction_time``): the driver acts on the situation
  of :math:`T'` ago, anticipated over it at constant relative speed, the HDM's temporal anticipation:
  :math:`s' = s(t - T') - T' \Delta v(t - T')`, :math:`v' = v(t - T') + T' \dot v(t - T')`;
* **estimation errors** that persist over seconds: the gap is seen as :math:`s' e^{V_s w_s}` and the approach
  rate as :math:`\Delta v' - s' \sigma_r w_l`, where :math:`w_s, w_l` are independent Wiener-like processes of
  unit variance and correlation time :math:`\tilde\tau` (``error_time``), stepped exactly as Ornstein-Uhlenbeck
  processes (:func:`~.noise.ou_step`); :math:`V_s` (``distance_error``) is the relative error of the estimated
  gap, :math:`\sigma_r` (``approach_error``, 1/s) that of the inverse time to collision;
* **spatial anticipation** over ``leaders`` vehicles ahead in the lane: the IDM's interaction term summed over the
  :math:`j`-th leaders with the gaps to them, normalised by :math:`\sum_j 1/j^2` over the leaders present so that
  a platoon of equal gaps keeps the IDM's equilibrium (and one leader is the IDM):

  .. math:: \dot v = a \Big[1 - (v / v_0)^4 - \frac{\sum_j \big(s^*(v, v - v_j) / s_j\big)^2}{\sum_j 1 / j^2}\Big];

* **variation within a driver**: the desired time gap and desired speed drift, :math:`T_\alpha(t) = T_\alpha
  e^{\sigma_d w_T(t)}`, :math:`v_{0,\alpha}(t) = v_{0,\alpha} e^{\sigma_d w_v(t)}`, with :math:`\sigma_d`
  (``drift``) and slow unit-variance processes of correlation time ``drift_time``; between drivers the
  parameters vary as their population draws them (:class:`~.simulator.Drivers`).

With every setting at zero and one leader the model is the IDM, step for step (to rounding). Lane changes (MOBIL)
keep the instantaneous, exact view: the HDM is about following.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .car_following import MAX_DECELERATION, anticipated_interaction
from .noise import ou_step


@dataclass(frozen=True)
class HumanDriving:
    """The human driver model's settings (see the module docstring); the defaults are the HDM paper's
    typical values where it gives them.

    Args:
        reaction_time: (low, high) of each driver's reaction time T' (s), uniform; at most :data:`MAX_REACTION`.
        distance_error: V_s, the relative error of the estimated gap.
        approach_error: sigma_r (1/s), the error of the estimated inverse time to collision.
        error_time: the correlation time of the estimation errors (s).
        leaders: the vehicles ahead the driver looks at (n_a >= 1).
        drift: sigma_d, the relative variation of a driver's desired time gap and speed over time.
        drift_time: the correlation time of that variation (s).
    """

    reaction_time: tuple = (0.6, 1.2)
    distance_error: float = 0.05
    approach_error: float = 0.01
    error_time: float = 20.0
    leaders: int = 3
    drift: float = 0.1
    drift_time: float = 300.0

    def __post_init__(self):
        low, high = self.reaction_time
        if not 0 <= low <= high <= MAX_REACTION:
            raise ValueError(f"HumanDriving.reaction_time must be 0 <= low <= high <= {MAX_REACTION}, "
                             f"got {self.reaction_time}")  # fmt: skip
        if not isinstance(self.leaders, int) or self.leaders < 1:
            raise ValueError(f"HumanDriving.leaders must be a whole number >= 1, got {self.leaders!r}")
        for name in ("distance_error", "approach_error", "error_time", "drift", "drift_time"):
            if not getattr(self, name) >= 0:
                raise ValueError(f"HumanDriving.{name} must be >= 0, got {getattr(self, name)}")

    def memory(self, dt: float) -> int:
        """Steps of the past a driver's perception keeps (its longest reaction time, and the present)."""
        return int(round(self.reaction_time[1] / dt)) + 1


#: The longest reaction time a driver may have (s): the memory of past situations every vehicle keeps.
MAX_REACTION = 3.0
#: The unit-variance processes each human driver carries: gap and approach-rate errors, time-gap and speed drift.
PROCESSES = ("w_s", "w_l", "w_T", "w_v")
#: What every vehicle's memory keeps of its own past, step by step, for the drivers behind it and itself.
REMEMBERED = ("pos", "v", "acc")


def new_drivers(human: HumanDriving, rng: np.random.Generator, n: int, dt: float, reaction=None) -> dict:
    """The per-vehicle state of ``n`` new vehicles: reaction lags (steps; of the drivers' own ``reaction`` times
    where given, e.g. drawn from fitted vehicles, within ``human.reaction_time``), the processes of
    :data:`PROCESSES` drawn from their stationary law, and an empty memory (``past_*`` of :data:`REMEMBERED`,
    filled on entry)."""
    low, high = human.reaction_time
    drawn = rng.uniform(low, high, n)
    seconds = drawn if reaction is None else np.clip(np.asarray(reaction, float), low, high)
    state = {"lag": np.round(seconds / dt).astype(np.int64)}
    state.update({name: rng.standard_normal(n) for name in PROCESSES})
    state.update({f"past_{q}": np.full((n, human.memory(dt)), np.nan) for q in REMEMBERED})
    return state


def step_processes(fleet: dict, human: HumanDriving, rng: np.random.Generator, dt: float) -> None:
    """Advance every driver's error and drift processes by ``dt``."""
    for name, tau in (("w_s", human.error_time), ("w_l", human.error_time), ("w_T", human.drift_time),
                      ("w_v", human.drift_time)):  # fmt: skip
        fleet[name] = ou_step(fleet[name], rng, 1.0, tau, dt)


def remember(fleet: dict, step: int) -> None:
    """Keep this step's position, speed and acceleration of every vehicle in its memory (a ring over
    :meth:`HumanDriving.memory` steps); a vehicle new on the road remembers its present as its whole past."""
    slot = step % fleet["past_pos"].shape[1]
    for name in REMEMBERED:
        past, now = fleet[f"past_{name}"], np.asarray(fleet[name], float)
        fresh = np.isnan(past[:, slot])
        past[fresh] = now[fresh, None]
        past[:, slot] = now


def perceived(fleet: dict, step: int, dt: float, leaders: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Each driver's view of its ``leaders`` (``[n, J]`` fleet indices, -1 where none): from the positions and
    speeds of its reaction time ago, anticipated over it (the module docstring's :math:`s', v'`). Returns the
    perceived own speed ``[n]``, gaps ``[n, J]`` (inf where there is no such leader) and approach rates ``[n, J]``
    (own speed less the leader's, remembered)."""
    memory = fleet["past_pos"].shape[1]
    slot = (step - fleet["lag"]) % memory
    rows = np.arange(len(slot))
    own_pos, own_v, own_acc = (fleet[f"past_{q}"][rows, slot] for q in REMEMBERED)
    lag_s = fleet["lag"] * dt
    v_seen = np.maximum(own_v + lag_s * own_acc, 0.0)
    has, lead = leaders >= 0, np.maximum(leaders, 0)
    lead_pos, lead_v = fleet["past_pos"][lead, slot[:, None]], fleet["past_v"][lead, slot[:, None]]
    dv = own_v[:, None] - lead_v
    gap = lead_pos - fleet["length"][lead] - own_pos[:, None] - lag_s[:, None] * dv
    return v_seen, np.where(has, gap, np.inf), np.where(has, dv, 0.0)


def hdm_acceleration(p: dict, human: HumanDriving, v, gaps, approach) -> np.ndarray:
    r"""The HDM's acceleration (the module docstring) of drivers with parameters ``p`` (their ``v0``, ``T``, ``a``,
    ``b``, ``s0``, drifted by ``w_T``, ``w_v``; error processes ``w_s``, ``w_l``) at perceived speed ``v``, with
    the perceived gaps ``[n, leaders]`` (inf where there is no such leader) and approach rates ``[n, leaders]``
    (own speed less the leader's)."""
    v0 = p["v0"] * np.exp(human.drift * p["w_v"])
    time_gap = p["T"] * np.exp(human.drift * p["w_T"])
    present = np.isfinite(gaps)
    gaps = np.where(present, gaps, 1.0)
    gap_seen = np.where(present, gaps * np.exp(human.distance_error * p["w_s"])[:, None], np.inf)
    dv = approach - gaps * human.approach_error * p["w_l"][:, None]
    column = {k: p[k][:, None] for k in ("s0", "a", "b")}
    interaction = anticipated_interaction(v[:, None], gap_seen, dv, {**column, "T": time_gap[:, None]})
    free = 1.0 - (v / v0) ** 4
    return np.maximum(p["a"] * (free - interaction), -MAX_DECELERATION)
