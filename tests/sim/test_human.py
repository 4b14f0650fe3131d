"""Human drivers (the human driver model on the IDM): its limits, its memory, and what it does to traffic."""

import numpy as np
import pytest

from swift_pyg.sim import HumanDriving, Road, SimConfig, idm, simulate
from swift_pyg.sim.human import hdm_acceleration, new_drivers, perceived, remember

EXACT = HumanDriving(reaction_time=(0.0, 0.0), distance_error=0.0, approach_error=0.0, leaders=1, drift=0.0)
DRIVER = {name: np.array([value]) for name, value in (("v0", 30.0), ("T", 1.4), ("a", 1.2), ("b", 2.0), ("s0", 2.0))}
DRIVER.update({name: np.zeros(1) for name in ("w_s", "w_l", "w_T", "w_v")})


def run(human, **overrides):
    config = dict(road=Road(on_ramp=None), demand=4000.0, minutes=0.5, warmup_minutes=0.5, seed=3)
    return simulate(SimConfig(**{**config, **overrides}, human=human))


def test_with_every_setting_at_zero_the_run_is_the_idms():
    """The same vehicles at the same places, to rounding: the IDM sees an open road as a leader 1e9 m ahead, the
    human driver model as no leader."""
    exact, idm_run = run(EXACT).columns, run(None).columns
    for column in ("Vehicle_ID", "Frame_ID", "Lane_ID"):
        assert np.array_equal(exact[column], idm_run[column]), column
    for column in ("Local_Y", "v_Vel", "v_Acc"):
        assert np.allclose(exact[column], idm_run[column], rtol=0, atol=1e-6), column


def test_one_leader_is_the_idm_and_a_platoon_of_equal_gaps_keeps_its_equilibrium():
    v, gap, v_lead = np.array([20.0]), np.array([35.0]), np.array([18.0])
    one = hdm_acceleration(DRIVER, EXACT, v, gap[:, None], (v - v_lead)[:, None])
    assert one == pytest.approx(idm(v, gap, v_lead, DRIVER))
    # the IDM's equilibrium gap s, seen over three leaders j s ahead at the same speed: still no acceleration
    s = (2.0 + 20.0 * 1.4) / np.sqrt(1 - (20.0 / 30.0) ** 4)
    three = HumanDriving(reaction_time=(0, 0), distance_error=0, approach_error=0, leaders=3, drift=0)
    at_rest = hdm_acceleration(DRIVER, three, v, np.array([[s, 2 * s, 3 * s]]), np.zeros((1, 3)))
    assert at_rest == pytest.approx([0.0], abs=1e-9)
    # a leader further ahead braking hard is seen by the anticipating driver only
    slower = hdm_acceleration(DRIVER, three, v, np.array([[s, 2 * s, 3 * s]]), np.array([[0.0, 0.0, 15.0]]))
    assert slower < at_rest


def test_estimation_errors_and_drift_change_what_the_driver_does():
    v, gaps, approach = np.array([20.0]), np.array([[30.0]]), np.array([[0.0]])
    errors = HumanDriving(distance_error=0.2, approach_error=0.05, leaders=1)
    seen_far = hdm_acceleration({**DRIVER, "w_s": np.ones(1)}, errors, v, gaps, approach)
    seen_near = hdm_acceleration({**DRIVER, "w_s": -np.ones(1)}, errors, v, gaps, approach)
    assert seen_near < hdm_acceleration(DRIVER, errors, v, gaps, approach) < seen_far  # a gap seen too long: closer
    # a driver whose desired time gap drifted up brakes more at the same gap
    assert hdm_acceleration({**DRIVER, "w_T": np.ones(1)}, errors, v, gaps, approach) < hdm_acceleration(
        DRIVER, errors, v, gaps, approach
    )


def test_a_driver_acts_on_the_situation_of_its_reaction_time_ago_anticipated_over_it():
    human = HumanDriving(reaction_time=(0.5, 0.5), leaders=1)
    fleet = new_drivers(human, np.random.default_rng(0), 2, dt=0.1)
    fleet["length"] = np.array([4.5, 4.5])
    assert fleet["lag"].tolist() == [5, 5] and fleet["past_pos"].shape == (2, human.memory(0.1))
    leader = np.array([[1], [-1]])  # vehicle 0 follows vehicle 1
    for step in range(12):  # vehicle 1 drives at 20 m/s from 50 m, vehicle 0 at 15 m/s from 0 m accelerating 1 m/s^2
        t = step * 0.1
        fleet.update(pos=np.array([15 * t + 0.5 * t * t, 50 + 20 * t]), v=np.array([15 + t, 20.0]),
                     acc=np.array([1.0, 0.0]))  # fmt: skip
        remember(fleet, step)
    v_seen, gaps, approach = perceived(fleet, 11, 0.1, leader)
    t = 0.6  # step 11 less 5
    own_then, lead_then, v_then = 15 * t + 0.5 * t * t, 50 + 20 * t, 15 + t
    dv = v_then - 20.0
    assert gaps[0, 0] == pytest.approx(lead_then - 4.5 - own_then - 0.5 * dv)  # anticipated at constant dv
    assert v_seen[0] == pytest.approx(v_then + 0.5 * 1.0) and approach[0, 0] == pytest.approx(dv)
    assert np.isinf(gaps[1, 0]), "no leader: no gap"
    with pytest.raises(ValueError, match="reaction_time"):
        HumanDriving(reaction_time=(1.0, 0.5))
    with pytest.raises(ValueError, match="follow the IDM"):
        SimConfig(car_following="ovm", human=HumanDriving())


def test_human_drivers_accelerate_less_smoothly_and_carry_their_reaction_times():
    human_run, idm_run = run(HumanDriving()), run(None)
    assert human_run.columns["v_Acc"].std() > 1.2 * idm_run.columns["v_Acc"].std()
    reaction = human_run.drivers["reaction_time"]
    assert 0.6 - 1e-9 <= reaction.min() and reaction.max() <= 1.2 + 1e-9 and reaction.std() > 0.1
    assert "reaction_time" not in idm_run.drivers
