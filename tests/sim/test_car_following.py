import numpy as np
import pytest

from swift_pyg.sim import acceleration, idm, optimal_velocity, ovm


def params(**kw):
    p = dict(v0=30.0, T=1.5, a=1.0, b=2.0, s0=2.0, kappa=1.0, s_c=25.0, width=10.0)
    p.update(kw)
    return {k: np.array([v]) for k, v in p.items()}


def test_idm_free_road_and_equilibrium():
    p = params()
    assert idm(np.array([0.0]), np.array([1e9]), np.array([0.0]), p)[0] == pytest.approx(1.0)
    assert idm(np.array([30.0]), np.array([1e9]), np.array([30.0]), p)[0] == pytest.approx(0.0, abs=1e-9)
    # Equilibrium gap at v: s_e = (s0 + vT) / sqrt(1 - (v/v0)^4), where acceleration vanishes.
    v = 20.0
    s_e = (2.0 + v * 1.5) / np.sqrt(1 - (v / 30.0) ** 4)
    assert idm(np.array([v]), np.array([s_e]), np.array([v]), p)[0] == pytest.approx(0.0, abs=1e-9)


def test_optimal_velocity_limits_and_ovm_relaxation():
    assert optimal_velocity(0.0, 30.0, 25.0, 10.0) == pytest.approx(0.0)
    assert optimal_velocity(1e6, 30.0, 25.0, 10.0) == pytest.approx(30.0)
    assert np.all(np.diff(optimal_velocity(np.linspace(0, 200, 50), 30.0, 25.0, 10.0)) > 0)
    p = params(kappa=0.5)
    gap = np.array([40.0])
    assert ovm(np.array([5.0]), gap, np.array([0.0]), p)[0] == pytest.approx(
        0.5 * (optimal_velocity(40.0, 30, 25, 10) - 5.0)
    )


def test_acceleration_selects_drivers_and_caps_braking():
    p = {k: np.concatenate([v, v * 2]) for k, v in params().items()}
    acc = acceleration("idm", np.array([10.0, 10.0]), np.array([0.5, 1e9]), np.array([0.0, 0.0]), p, np.array([0, 1]))
    assert acc[0] == -9.0 and acc[1] == pytest.approx(2.0 * (1 - (10 / 60) ** 4))
