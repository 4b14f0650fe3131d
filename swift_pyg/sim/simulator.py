"""A vectorized microscopic simulator of a multi-lane highway, the embedded default data source.

Each step (``dt``, default 0.1 s = NGSIM's 10 Hz) acts on all vehicles at once with numpy:

1. neighbours: vehicles sorted by (lane, position); leaders and followers in any lane by binary search;
2. car-following (IDM or OVM, :mod:`.car_following`) against the leader or the end of an ending lane;
3. lane changes by MOBIL (Kesting, Treiber & Helbing 2007): incentive
   ``a_c' - a_c + p (a_n' - a_n + a_o' - a_o) > threshold`` and safety ``a_n' >= -b_safe``, with a bias
   that pushes drivers out of a lane that ends (on-ramp, lane drop) and polite drivers beside the end of
   such a lane yielding to the merging car (cooperative merging); simultaneous changes into the same gap
   are resolved front first; a lane change moves the car laterally over ``lane_change_time``;
4. ballistic update capped so that no vehicle overruns its leader's new position; inflow at the upstream end
   (and the on-ramp) as Poisson arrivals of the demand, queued while there is no room; outflow at the downstream end.

Drivers are heterogeneous (desired speed, time gap, acceleration, politeness; a share of trucks), with
``acceleration_noise`` noisy (an Ornstein-Uhlenbeck term on every acceleration, :mod:`.noise`), and with
``human`` human: reaction times, estimation errors that persist, anticipation over several leaders and drift
within a driver over time (the human driver model on the IDM, :mod:`.human`). The run is
seeded and deterministic. The result is in NGSIM's column layout (SI units), so
:func:`swift_pyg.data.write_ngsim_raw` writes files the NGSIM loader reads unchanged.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass, field

import numpy as np
from tqdm.auto import tqdm

from ..flow.ovm import OptimalVelocityModel
from ..flow.statistics import REGIMES, regime_of_spacing
from .car_following import MAX_DECELERATION, acceleration
from .human import HumanDriving, hdm_acceleration, new_drivers, perceived, remember, step_processes
from .noise import ou_step
from .road import Road

INF = 1e9
RECORD_HZ = 10.0  # trajectories are recorded at NGSIM's rate
#: Version of the simulator's output: part of the simulated datasets' raw-file key, raised whenever the same
#: configuration would produce other trajectories.
SIMULATOR_VERSION = 1


@dataclass(frozen=True)
class Drivers:
    """Distributions of driver and vehicle parameters (SI units)."""

    v0: float = 30.0  # mean desired speed (m/s); each driver scales it by N(1, v0_spread)
    v0_spread: float = 0.1
    time_gap: tuple = (1.0, 1.8)  # IDM T (s), uniform
    max_accel: tuple = (0.8, 1.5)  # IDM a (m/s^2), uniform
    comfortable_decel: float = 2.0  # IDM b (m/s^2)
    min_gap: float = 2.0  # IDM s0 (m)
    kappa: tuple = (0.8, 1.2)  # OVM sensitivity a (1/s), uniform
    ovm_s_c: float = 25.0  # OVM inflection spacing s_c (m)
    ovm_width: float = 10.0  # OVM width w (m)
    politeness: tuple = (0.0, 0.5)  # MOBIL p, uniform
    truck_share: float = 0.08
    car_length: tuple = (4.0, 5.5)
    truck_length: float = 12.0
    truck_v0: float = 25.0

    def sample(self, rng: np.random.Generator, n: int) -> dict:
        truck = rng.random(n) < self.truck_share
        v0 = np.where(truck, self.truck_v0, self.v0) * np.clip(rng.normal(1.0, self.v0_spread, n), 0.6, 1.4)
        return {
            "v0": v0,
            "T": rng.uniform(*self.time_gap, n),
            "b": np.full(n, self.comfortable_decel),
            "a": np.where(truck, 0.5, rng.uniform(*self.max_accel, n)),
            "s0": np.full(n, self.min_gap),
            "kappa": rng.uniform(*self.kappa, n),
            "s_c": np.full(n, self.ovm_s_c),
            "width": np.full(n, self.ovm_width),
            "politeness": rng.uniform(*self.politeness, n),
            "length": np.where(truck, self.truck_length, rng.uniform(*self.car_length, n)),
            "width_m": np.where(truck, 2.5, 1.8),
            "cls": np.where(truck, 3, 2),
        }


@dataclass(frozen=True)
class SimConfig:
    """A simulation run. ``demand`` is the upstream inflow over all through lanes (veh/h)."""

    road: Road = field(default_factory=Road)
    demand: float = 3000.0
    minutes: float = 10.0
    warmup_minutes: float = 1.0
    dt: float = 0.1
    car_following: str = "idm"
    drivers: Drivers = field(default_factory=Drivers)
    # MOBIL a_thr (m/s^2), or (free, synchronized, congested): by the regime of the spacing the driver would have in
    # the target lane (Definitions 2-4 with the regime OVM regime_ovm, as the realism report counts a lane change in
    # the regime of its first row in the new lane)
    lane_change_threshold: float | tuple = 0.2
    regime_ovm: str = "highway"
    safe_decel: float = 4.0  # MOBIL b_safe (m/s^2)
    ending_lane_bias: float = 2.0  # incentive to leave a lane that ends ahead (m/s^2)
    merge_zone: float = 200.0  # last metres of an ending lane where neighbours yield (m)
    yield_politeness: float = 0.2  # drivers at least this polite yield to mergers
    lane_change_time: float = 3.0  # lateral move duration (s)
    lane_change_cooldown: float = 4.0  # minimum time between two lane changes of a driver (s)
    # driver noise (sigma m/s^2, tau s) added to every acceleration (.noise); () for none
    acceleration_noise: tuple = ()
    # human drivers (reaction time, estimation errors, anticipation, drift: .human) on the IDM; None for none
    human: HumanDriving | None = None
    seed: int = 0

    def __post_init__(self):
        if self.car_following not in ("idm", "ovm"):
            raise ValueError(f"car_following must be 'idm' or 'ovm', got {self.car_following!r}")
        if isinstance(self.human, dict):
            object.__setattr__(self, "human", HumanDriving(**self.human))
        threshold = self.lane_change_threshold
        if isinstance(threshold, (int, float)):
            object.__setattr__(self, "lane_change_threshold", float(threshold))
        else:
            object.__setattr__(self, "lane_change_threshold", tuple(float(t) for t in threshold))
            if len(self.lane_change_threshold) != len(REGIMES):
                raise ValueError(f"lane_change_threshold: one value, or one per regime {REGIMES}, got {threshold}")
        if self.human is not None and self.car_following != "idm":
            raise ValueError(f"human drivers follow the IDM (the human driver model), not {self.car_following!r}")
        if self.demand < 0 or self.minutes <= 0 or self.dt <= 0:
            raise ValueError(f"demand must be >= 0 and minutes, dt > 0, got {self}")
        noise = tuple(self.acceleration_noise)
        if noise and (len(noise) != 2 or noise[0] < 0 or noise[1] < 0):
            raise ValueError(f"acceleration_noise must be () or (sigma >= 0, tau >= 0), got {self.acceleration_noise}")
        ratio = 1.0 / (RECORD_HZ * self.dt)
        if abs(ratio - round(ratio)) > 1e-9:
            raise ValueError(f"dt must divide the recording interval 1/{RECORD_HZ:g} s, got {self.dt}")

    @property
    def record_every(self) -> int:
        return int(round(1.0 / (RECORD_HZ * self.dt)))


@dataclass
class SimResult:
    """Recorded trajectories in NGSIM's columns (SI units, ``Frame_ID`` at :data:`RECORD_HZ`), a summary and
    ``drivers``: every inserted vehicle's parameters (:meth:`Drivers.sample`'s keys and ``id``, its
    ``Vehicle_ID``), the ground truth of a calibration."""

    columns: dict
    summary: dict
    config: SimConfig
    drivers: dict = field(default_factory=dict)


class _Fleet:
    """The vehicles on the road: one array per attribute, all of the same length."""

    def __init__(self):
        self.a = {}

    def __len__(self):
        return len(self.a["pos"]) if self.a else 0

    def __getattr__(self, name):
        try:
            return self.__dict__["a"][name]
        except KeyError:
            raise AttributeError(name) from None

    def add(self, new: dict):
        self.a = new if not self.a else {k: np.concatenate((v, new[k])) for k, v in self.a.items()}

    def keep(self, mask):
        self.a = {k: v[mask] for k, v in self.a.items()}


class Simulator:
    """Runs a :class:`SimConfig` (see the module docstring): ``Simulator(config).run()``."""

    def __init__(self, config: SimConfig):
        self.config = config
        self.road = config.road
        self.rng = np.random.default_rng(config.seed)
        # the human drivers' own draws, apart: with every human setting at zero a run is the IDM's, vehicle for vehicle
        self.human_rng = np.random.default_rng((config.seed, 1))
        self.lane_start, self.lane_end = self.road.lane_extent()
        self.fleet = _Fleet()
        self.next_id = 1
        self.queue = np.zeros(self.road.num_lanes, dtype=np.int64)
        self.arrived = 0
        self.inserted = []  # the parameters of every inserted vehicle, for SimResult.drivers
        self.key_scale = self.road.length + 1000.0
        self.steps_done = 0
        self.regime_ovm = OptimalVelocityModel.named(config.regime_ovm)

    # -- neighbours ---------------------------------------------------------------------------------
    def _sort(self):
        f = self.fleet
        self.order = np.argsort(f.lane * self.key_scale + f.pos, kind="stable")
        self.sorted_key = (f.lane * self.key_scale + f.pos)[self.order]
        self.sorted_lane = f.lane[self.order]

    def _around(self, lane, pos):
        """Leader (first vehicle strictly ahead) and follower (at or behind) in ``lane``; -1 where none."""
        n = len(self.order)
        i = np.searchsorted(self.sorted_key, lane * self.key_scale + pos, side="right")
        lead_ok = (i < n) & (self.sorted_lane[np.minimum(i, n - 1)] == lane)
        fol_ok = (i > 0) & (self.sorted_lane[np.maximum(i - 1, 0)] == lane)
        return (
            np.where(lead_ok, self.order[np.minimum(i, n - 1)], -1),
            np.where(fol_ok, self.order[np.maximum(i - 1, 0)], -1),
        )

    def _own_neighbours(self):
        n = len(self.order)
        rank = np.empty(n, dtype=np.int64)
        rank[self.order] = np.arange(n)
        ahead, behind = np.minimum(rank + 1, n - 1), np.maximum(rank - 1, 0)
        lane = self.fleet.lane
        leader = np.where((rank + 1 < n) & (self.sorted_lane[ahead] == lane), self.order[ahead], -1)
        follower = np.where((rank > 0) & (self.sorted_lane[behind] == lane), self.order[behind], -1)
        return leader, follower

    def _gap(self, subject_pos, lane, leader):
        """Gap and leader speed of vehicles at ``subject_pos`` in ``lane`` behind ``leader`` (or -1),
        with the end of an ending lane as a standing obstacle."""
        f = self.fleet
        has = leader >= 0
        lead = np.maximum(leader, 0)
        gap = np.where(has, f.pos[lead] - f.length[lead] - subject_pos, INF)
        v_lead = np.where(has, f.v[lead], 0.0)
        end = self.lane_end[lane]
        to_end = np.where(end < self.road.length, end - subject_pos, INF)
        return np.minimum(gap, to_end), np.where(to_end < gap, 0.0, v_lead)

    def _acc(self, subject, gap, v_lead):
        return acceleration(self.config.car_following, self.fleet.v[subject], gap, v_lead, self.fleet.a, subject)

    # -- lane changes -------------------------------------------------------------------------------
    def _yield_to_mergers(self, acc):
        """Cooperative merging: a polite driver next to a vehicle that must leave an ending lane within
        ``merge_zone`` metres treats it as its leader, if that needs no more than ``safe_decel``."""
        cfg, f = self.config, self.fleet
        end = self.lane_end[f.lane]
        merging = np.flatnonzero((end < self.road.length) & (end - f.pos < cfg.merge_zone) & (f.lane > 0))
        if not len(merging):
            return acc
        _, fol = self._around(f.lane[merging] - 1, f.pos[merging])
        ok = fol >= 0
        m, fol = merging[ok], fol[ok]
        a_yield = self._acc(fol, f.pos[m] - f.length[m] - f.pos[fol], f.v[m])
        polite = (
            (f.politeness[fol] >= cfg.yield_politeness)
            & (a_yield >= -cfg.safe_decel)
            & (f.pos[m] - f.length[m] > f.pos[fol])
        )
        acc = acc.copy()
        np.minimum.at(acc, fol[polite], a_yield[polite])
        return acc

    def _threshold(self, subject, leader):
        """The MOBIL threshold of ``subject`` vehicles moving in behind ``leader`` (-1: none): the one, or that of
        the regime of the spacing they would have (free without a leader)."""
        threshold = self.config.lane_change_threshold
        if isinstance(threshold, float):
            return threshold
        f = self.fleet
        spacing = np.where(leader >= 0, f.pos[np.maximum(leader, 0)] - f.pos[subject], INF)
        return np.asarray(threshold)[regime_of_spacing(np.minimum(spacing, 1e3), self.regime_ovm)]

    def _lane_changes(self, acc, leader, follower):
        cfg, f = self.config, self.fleet
        n = len(f)
        best_gain = np.full(n, -INF)
        best_lane = f.lane.copy()
        best_acc = acc.copy()
        # Every move to the left and to the right at once: the candidates of both directions, left ones first.
        ready = f.cooldown <= 0
        c, tl = [], []
        for d in (-1, 1):
            target = f.lane + d
            ok = ready & (target >= 0) & (target < self.road.lanes)
            t = np.clip(target, 0, self.road.lanes - 1)
            ok &= (self.lane_start[t] <= f.pos) & (f.pos < self.lane_end[t])
            c.append(np.flatnonzero(ok))
            tl.append(target[c[-1]])
        lefts = len(c[0])
        c, tl = np.concatenate(c), np.concatenate(tl)
        if not len(c):
            return best_acc, 0
        new_lead, new_fol = self._around(tl, f.pos[c])
        gap_c, vl_c = self._gap(f.pos[c], tl, new_lead)
        a_c = self._acc(c, gap_c, vl_c)
        # New follower: before (behind new_lead, its current acceleration) and after (behind c).
        has_f = new_fol >= 0
        nf = np.maximum(new_fol, 0)
        gap_f = f.pos[c] - f.length[c] - f.pos[nf]
        a_f_new = np.where(has_f, self._acc(nf, gap_f, f.v[c]), 0.0)
        a_f_old = np.where(has_f, acc[nf], 0.0)
        # Old follower: before (behind c) and after (behind c's leader).
        has_o = follower[c] >= 0
        of = np.maximum(follower[c], 0)
        gap_o, vl_o = self._gap(f.pos[of], f.lane[c], leader[c])
        a_o_new = np.where(has_o, self._acc(of, gap_o, vl_o), 0.0)
        a_o_old = np.where(has_o, acc[of], 0.0)
        safe = (gap_c > 0) & (~has_f | ((gap_f > 0) & (a_f_new >= -cfg.safe_decel)))
        leaving_ending = self.lane_end[f.lane[c]] < self.road.length
        gain = (
            a_c
            - acc[c]
            + f.politeness[c] * (a_f_new - a_f_old + a_o_new - a_o_old)
            - self._threshold(c, new_lead)
            + cfg.ending_lane_bias * leaving_ending
        )
        for side in (slice(0, lefts), slice(lefts, None)):  # the right only where it gains more than the left
            cs, g = c[side], gain[side]
            better = safe[side] & (g > 0) & (g > best_gain[cs])
            best_gain[cs[better]], best_lane[cs[better]], best_acc[cs[better]] = (
                g[better],
                tl[side][better],
                a_c[side][better],
            )
        movers = np.flatnonzero(best_lane != f.lane)
        if len(movers) > 1:
            # Two drivers moving into the same lane too close to each other: only the front one goes.
            o = movers[np.lexsort((f.pos[movers], best_lane[movers]))]
            same = best_lane[o[1:]] == best_lane[o[:-1]]
            close = f.pos[o[1:]] - f.length[o[1:]] - f.pos[o[:-1]] < f.length[o[:-1]] + 2 * f.s0[o[:-1]]
            # o is sorted rear to front within a lane; the rear of each conflicting pair stays.
            cancel = o[:-1][same & close]
            best_lane[cancel], best_acc[cancel] = f.lane[cancel], acc[cancel]
            movers = np.flatnonzero(best_lane != f.lane)
        if len(movers):
            f.a["offset"][movers] += (f.lane[movers] - best_lane[movers]) * self.road.lane_width
            f.a["lane"] = best_lane
            f.a["cooldown"][movers] = cfg.lane_change_cooldown
        return best_acc, len(movers)

    # -- inflow -------------------------------------------------------------------------------------
    def _inflow(self):
        cfg, road = self.config, self.road
        rates = np.zeros(road.num_lanes)
        rates[: road.lanes] = cfg.demand / road.lanes / 3600.0
        if road.on_ramp is not None:
            rates[-1] = road.on_ramp.demand / 3600.0
        arrivals = self.rng.poisson(rates * cfg.dt)
        self.queue += arrivals
        self.arrived += int(arrivals.sum())
        lanes = np.flatnonzero(self.queue > 0)
        if not len(lanes):
            return
        drivers = cfg.drivers.sample(self.rng, len(lanes))
        entry = self.lane_start[lanes]
        v_entry = drivers["v0"].copy()
        if road.on_ramp is not None:
            v_entry[lanes == road.num_lanes - 1] = np.minimum(
                v_entry[lanes == road.num_lanes - 1], road.on_ramp.entry_speed
            )
        gap, v_lead = np.full(len(lanes), INF), np.full(len(lanes), INF)
        if len(self.fleet):
            self._sort()
            leader, _ = self._around(lanes, entry - 1e-6)
            gap, v_lead = self._gap(entry, lanes, leader)
        v_entry = np.minimum(v_entry, v_lead)
        room = gap > drivers["s0"] + v_entry * drivers["T"] + drivers["length"]
        if not room.any():
            return
        sel = np.flatnonzero(room)
        n = len(sel)
        new = {k: v[sel] for k, v in drivers.items()}
        new.update(
            pos=entry[sel] + new["length"],
            lane=lanes[sel],
            v=v_entry[sel],
            acc=np.zeros(n),
            offset=np.zeros(n),
            cooldown=np.zeros(n),
            noise=self._stationary_noise(n),
            id=np.arange(self.next_id, self.next_id + n),
        )
        if cfg.human is not None:
            new.update(new_drivers(cfg.human, self.human_rng, n, cfg.dt, new.get("reaction_time")))
            new["reaction_time"] = new["lag"] * cfg.dt
        self.next_id += n
        self.inserted.append({k: new[k] for k in (*drivers, "id", *(("reaction_time",) if cfg.human else ()))})
        self.queue[lanes[sel]] -= 1
        self.fleet.add(new)

    def _stationary_noise(self, n: int) -> np.ndarray:
        """The driver noise of ``n`` new vehicles, drawn from its stationary law (zeros without noise)."""
        if not self.config.acceleration_noise:
            return np.zeros(n)
        return self.config.acceleration_noise[0] * self.rng.standard_normal(n)

    # -- the loop -----------------------------------------------------------------------------------
    def step(self):
        """Advance all vehicles by ``dt``; returns the number of lane changes."""
        cfg, f = self.config, self.fleet
        self._inflow()
        if not len(f):
            return 0
        self._sort()
        leader, follower = self._own_neighbours()
        if cfg.human is None:
            acc = self._acc(np.arange(len(f)), *self._gap(f.pos, f.lane, leader))
        else:
            acc = self._human_acc(leader)
        acc = self._yield_to_mergers(acc)
        acc, changes = self._lane_changes(acc, leader, follower)
        if cfg.acceleration_noise:
            f.a["noise"] = ou_step(f.noise, self.rng, *cfg.acceleration_noise, cfg.dt)
            acc = np.maximum(acc + f.noise, -MAX_DECELERATION)
        if changes:
            self._sort()
            leader, _ = self._own_neighbours()
        dt, v = cfg.dt, f.v
        v_new = v + acc * dt
        dx = np.where(v_new >= 0, 0.5 * (v + v_new) * dt, -0.5 * v * v / np.minimum(acc, -1e-9))
        new_pos = self._no_overrun(f.pos + np.maximum(dx, 0.0), leader)
        dx = new_pos - f.pos
        f.a["pos"] = new_pos
        f.a["v"] = np.minimum(np.maximum(v_new, 0.0), 2.0 * dx / dt - v + 1e-12).clip(min=0.0)
        f.a["acc"] = acc
        step_lat = self.road.lane_width / cfg.lane_change_time * dt
        f.a["offset"] = np.sign(f.offset) * np.maximum(np.abs(f.offset) - step_lat, 0.0)
        f.a["cooldown"] = f.cooldown - dt
        self.steps_done += 1
        return changes

    def _human_acc(self, leader):
        """The human drivers' accelerations (:mod:`.human`): each acts on its memory of its ``leaders`` nearest
        vehicles ahead in its lane, and brakes for the end of an ending lane as the IDM would."""
        cfg, f, human = self.config, self.fleet, self.config.human
        remember(f.a, self.steps_done)
        step_processes(f.a, human, self.human_rng, cfg.dt)
        chain = [leader]
        for _ in range(human.leaders - 1):
            chain.append(np.where(chain[-1] >= 0, leader[np.maximum(chain[-1], 0)], -1))
        acc = hdm_acceleration(f.a, human, *perceived(f.a, self.steps_done, cfg.dt, np.stack(chain, 1)))
        end = self.lane_end[f.lane]
        ending = np.flatnonzero(end < self.road.length)
        if len(ending):
            acc[ending] = np.minimum(acc[ending], self._acc(ending, end[ending] - f.pos[ending], 0.0))
        return acc

    def _no_overrun(self, new_pos, leader, margin: float = 0.5):
        """Cap new positions so that no vehicle passes its leader's new rear (minus ``margin``) or the end
        of an ending lane; vehicles never move backwards. Iterates along platoons until nothing changes."""
        f = self.fleet
        end = self.lane_end[f.lane]
        new_pos = np.minimum(new_pos, np.where(end < self.road.length, np.maximum(f.pos, end - margin), INF))
        has, lead = leader >= 0, np.maximum(leader, 0)
        for _ in range(len(f)):
            limit = np.where(has, new_pos[lead] - f.length[lead] - margin, INF)
            capped = np.minimum(new_pos, np.maximum(f.pos, limit))
            if np.array_equal(capped, new_pos):
                break
            new_pos = capped
        return new_pos

    def _record(self, frame: int):
        f, road = self.fleet, self.road
        self._sort()
        leader, follower = self._own_neighbours()
        lead = np.maximum(leader, 0)
        spacing = np.where(leader >= 0, f.pos[lead] - f.pos, 0.0)
        return {
            "Vehicle_ID": f.id,
            "Frame_ID": np.full(len(f), frame),
            "Local_X": road.lane_centre(f.lane) + f.offset,
            "Local_Y": f.pos.copy(),
            "v_Length": f.length,
            "v_Width": f.width_m,
            "v_Class": f.cls,
            "v_Vel": f.v.copy(),
            "v_Acc": f.acc.copy(),
            "Lane_ID": f.lane + 1,
            "Preceding": np.where(leader >= 0, f.id[lead], 0),
            "Following": np.where(follower >= 0, f.id[np.maximum(follower, 0)], 0),
            "Space_Headway": spacing,
            "Time_Headway": np.where(f.v > 0.1, spacing / np.maximum(f.v, 0.1), 9999.99),
        }

    def run(self, progress: bool = False) -> SimResult:
        cfg = self.config
        warmup = int(round(cfg.warmup_minutes * 60 / cfg.dt))
        steps = warmup + int(round(cfg.minutes * 60 / cfg.dt))
        records, changes, exited = [], 0, 0
        for k in tqdm(range(steps), desc="simulating", disable=not progress, mininterval=0.5):
            changes += self.step()
            if len(self.fleet):
                out = self.fleet.pos >= self.road.length
                exited += int(out.sum())
                self.fleet.keep(~out)
            if k >= warmup and (k - warmup) % cfg.record_every == 0 and len(self.fleet):
                records.append(self._record((k - warmup) // cfg.record_every))
        columns = {
            k: np.concatenate([r[k] for r in records]) if records else np.zeros(0)
            for k in (records[0] if records else {"Vehicle_ID": None, "Frame_ID": None})
        }
        frames = columns["Frame_ID"]
        columns["Global_Time"] = frames * (1000.0 / RECORD_HZ)  # ms since the start, as NGSIM's epoch ms
        ids, counts = np.unique(columns["Vehicle_ID"], return_counts=True)
        columns["Total_Frames"] = counts[np.searchsorted(ids, columns["Vehicle_ID"])] if len(ids) else frames
        summary = {
            "vehicle_steps": int(len(frames)),
            "vehicles_recorded": int(len(ids)),
            "steps": steps,
            "arrived": self.arrived,
            "inserted": self.next_id - 1,
            "exited": exited,
            "still_queued": int(self.queue.sum()),
            "lane_changes": changes,
            "mean_speed": float(columns["v_Vel"].mean()) if len(frames) else float("nan"),
            "config": asdict(cfg),
        }
        drivers = {k: np.concatenate([d[k] for d in self.inserted]) for k in self.inserted[0]} if self.inserted else {}
        return SimResult(columns, summary, cfg, drivers)


def simulate(config: SimConfig | None = None, progress: bool = False, **overrides) -> SimResult:
    """Run one simulation; keyword overrides replace fields of ``config`` (default :class:`SimConfig`)."""
    config = SimConfig(**{**asdict_shallow(config or SimConfig()), **overrides})
    return Simulator(config).run(progress)


def config_key(config) -> dict:
    """``asdict(config)`` of a run's configuration (any dataclass): what identifies the run's output."""
    return asdict(config)


def asdict_shallow(config) -> dict:
    """The fields of a dataclass without converting nested dataclasses to dicts."""
    return {name: getattr(config, name) for name in config.__dataclass_fields__}
