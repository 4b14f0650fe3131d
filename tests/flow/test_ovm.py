import numpy as np
import pytest
import torch
from hypothesis import given, settings
from hypothesis import strategies as st

from swift_pyg.flow import OptimalVelocityModel, ring_road
from swift_pyg.flow.ovm import REGIME_OVMS

from ..conftest import NGSIM_US101 as US101

MODELS = [OptimalVelocityModel(), OptimalVelocityModel.highway()]


@pytest.mark.parametrize("model", MODELS)
def test_v_and_its_derivative(model):
    s = np.linspace(2, 150, 400)
    h = 1e-5
    assert np.allclose(model.dV(s), (model.V(s + h) - model.V(s - h)) / (2 * h), atol=1e-6)
    assert np.all(np.diff(model.V(s)) >= 0) and np.all(np.diff(model.V(s[s < 60])) > 0)
    assert model.V(1e4) == pytest.approx(model.free_speed)
    st_ = torch.tensor(s)
    assert torch.allclose(model.V(st_), torch.from_numpy(model.V(s))) and torch.allclose(
        model.dV(st_), torch.from_numpy(model.dV(s))
    )
    assert model.dV(model.peak_spacing) == pytest.approx(model.dV(s).max(), rel=1e-3)


@pytest.mark.parametrize("model", MODELS)
def test_stability_criterion_and_unstable_band(model):
    lo, hi = model.unstable_band()
    assert model.dV(lo) == pytest.approx(model.a / 2) and model.dV(hi) == pytest.approx(model.a / 2)
    s = np.array([lo - 1, (lo + hi) / 2, hi + 1])
    assert model.is_stable(s).tolist() == [True, False, True]
    assert model.is_stable((lo + hi) / 2, a=10.0)  # a larger sensitivity stabilises
    assert np.isnan(OptimalVelocityModel(a=10.0).unstable_band()[0])
    assert isinstance(model.is_stable(torch.tensor(s)), torch.Tensor)


@settings(max_examples=60, deadline=None)
@given(st.floats(-np.pi, np.pi), st.floats(3.0, 120.0), st.floats(0.2, 3.0))
def test_growth_rate_is_the_largest_real_root_of_the_characteristic_equation(k, s0, a):
    model = OptimalVelocityModel()
    d = model.dV(s0)
    roots = np.roots([1.0, a, -a * d * (np.exp(1j * k) - 1)])
    assert model.growth_rate(k, s0, a) == pytest.approx(roots.real.max(), abs=1e-7)
    # the same k as a tensor (float64: a float32 tensor would round k itself by up to 2e-7)
    assert model.growth_rate(torch.tensor(k, dtype=torch.float64), s0, a).item() == pytest.approx(
        roots.real.max(), abs=1e-7
    )


def test_long_wave_expansion_and_stability():
    model = OptimalVelocityModel()
    for s0 in (8.0, 17.0, 40.0):
        k = 1e-3
        assert model.growth_rate(k, s0) == pytest.approx(model.long_wave_coefficient(s0) * k * k, rel=1e-3)
        ks = np.linspace(-np.pi, np.pi, 721)
        unstable = (model.growth_rate(ks, s0) > 1e-12).any()
        assert unstable == (not model.is_stable(s0))


def test_ring_road_grows_or_decays_as_theorem_2_says():
    model = OptimalVelocityModel()
    lo, hi = model.unstable_band()
    spacings = np.array([lo - 3, lo + 2, model.peak_spacing, hi - 2, hi + 5])
    result = ring_road(model, spacings, n_vehicles=30, duration=200.0)
    expected = model.growth_rate(result["k"], spacings)
    assert np.allclose(result["growth"], expected, rtol=0.05, atol=2e-4)
    assert ((result["growth"] < 0) == model.is_stable(spacings)).all()
    # A higher mode of the highway calibration too.
    highway = OptimalVelocityModel.highway()
    s = np.array([20.0, 40.0, 70.0])
    r = ring_road(highway, s, n_vehicles=40, mode=3, duration=120.0)
    assert np.allclose(r["growth"], highway.growth_rate(r["k"], s), rtol=0.05, atol=2e-4)


def test_the_documented_unstable_band_is_the_computed_one():
    low, high = OptimalVelocityModel().unstable_band()
    assert (round(low, 1), round(high, 1)) == (9.3, 24.8)
    assert "between 9.3 and 24.8 m" in " ".join(OptimalVelocityModel.__doc__.split())


@pytest.mark.parametrize("true", [OptimalVelocityModel(), OptimalVelocityModel.highway()], ids=["urban", "highway"])
def test_fit_recovers_the_sensitivity_and_the_optimal_velocity(true):
    """On car-following data of the model itself (noisy accelerations), a within 5 % and V within 5 % of the
    free speed over the observed spacings."""
    rng = np.random.default_rng(0)
    s, v = rng.uniform(8, 90, 20_000), rng.uniform(0, 32, 20_000)
    fit = OptimalVelocityModel.fit(s, v, true.a * (true.V(s) - v) + rng.normal(0, 0.2, 20_000))
    grid = np.linspace(8, 90, 200)
    assert abs(fit.a / true.a - 1) < 0.05
    assert np.abs(fit.V(grid) - true.V(grid)).max() < 0.05 * true.free_speed
    with pytest.raises(ValueError, match="NaN"):
        OptimalVelocityModel.fit(np.full(20, np.nan), v[:20], v[:20])


def test_named_regime_ovms(tmp_path):
    import json

    assert OptimalVelocityModel.named("helbing_tilch") == OptimalVelocityModel()
    assert OptimalVelocityModel.named("highway") == OptimalVelocityModel.highway()
    (tmp_path / "fit.json").write_text(
        json.dumps({"v1": 1.0, "v2": 2.0, "c1": 0.1, "c2": 1.0, "length": 5.0, "a": 0.5})
    )
    assert OptimalVelocityModel.named(str(tmp_path / "fit.json")).a == 0.5
    with pytest.raises(ValueError, match="unknown regime OVM 'urban'"):
        OptimalVelocityModel.named("urban")


def test_fit_recovers_the_simulators_ovm():
    """A homogeneous OVM run of the simulator (one lane, identical drivers), converted to this parameterisation
    (gap = spacing - car length): a within 5 %, V within 5 % of the free speed. Rows at the braking limit are
    censored (the model asked for more) and left out."""
    from swift_pyg.sim import Road, SimConfig, simulate
    from swift_pyg.sim.car_following import MAX_DECELERATION
    from swift_pyg.sim.simulator import Drivers

    d = Drivers(v0_spread=0.0, kappa=(1.0, 1.0), truck_share=0.0, car_length=(4.5, 4.5), politeness=(0.0, 0.0))
    run = simulate(SimConfig(road=Road(length=1500.0, lanes=1), demand=1800.0, minutes=3.0, car_following="ovm",
                             drivers=d, seed=0))  # fmt: skip
    s, v, acc = (run.columns[k] for k in ("Space_Headway", "v_Vel", "v_Acc"))
    used = (s > 0) & (s < 150) & (acc > -MAX_DECELERATION + 1e-6)
    fit = OptimalVelocityModel.fit(s[used], v[used], acc[used])
    w, s_c, length = d.ovm_width, d.ovm_s_c, 4.5
    v2 = d.v0 / (1 + np.tanh(s_c / w))
    true = OptimalVelocityModel(v1=v2 * np.tanh(s_c / w), v2=v2, c1=1 / w, c2=(length + s_c - 5.0) / w, a=1.0)
    grid = np.linspace(np.percentile(s[used], 1), np.percentile(s[used], 99), 100)
    assert abs(fit.a - 1.0) < 0.05
    assert np.abs(fit.V(grid) - true.V(grid)).max() < 0.05 * true.free_speed


def test_fit_holds_the_sensitivity_within_its_bounds():
    """Accelerations that V(s) - v hardly explains drive an unbounded fit to a ~ 0; the bounded one stops at the
    bound and fits V for it."""
    rng = np.random.default_rng(1)
    s, v = rng.uniform(8, 90, 5_000), rng.uniform(0, 32, 5_000)
    with pytest.raises(ValueError, match=r"a is held at its bound 0.2 1/s"):
        OptimalVelocityModel.fit(s, v, rng.normal(0, 0.5, 5_000), a_bounds=(0.2, 5.0))
    with pytest.warns(UserWarning, match="not physical"):
        fit = OptimalVelocityModel.fit(s, v, rng.normal(0, 0.5, 5_000), a_bounds=(0.2, 5.0), strict=False)
    assert fit.a == pytest.approx(0.2)


def test_the_shipped_regime_ovms_are_physical_and_broken_ones_are_named():
    for name, make in REGIME_OVMS.items():
        assert make().physical_problems() == [], name
    problems = OptimalVelocityModel(v1=-10.0, v2=-3.0, c1=0.1, c2=-2.0).physical_problems()
    assert len(problems) == 3 and "does not increase" in problems[0] and "below the car length" in problems[1]
    assert "V at zero gap is" in problems[2]


@pytest.mark.skipif(not US101.is_dir(), reason="needs ../shared/data/ngsim/us101")
def test_the_fit_to_the_us101_rows_is_refused_with_what_failed():
    """The US-101 file's car-following rows (an incomplete recording, accelerations from smoothed positions) give
    no physical OVM: the fit says which checks fail instead of returning it silently."""
    from swift_pyg.data.ngsim_io import read_car_following

    rows = [read_car_following(path) for path in sorted(US101.glob("*.txt"))]
    obs = {k: np.concatenate([r[k] for r in rows]) for k in ("spacing", "speed", "acceleration")}
    with pytest.raises(ValueError, match="not physical") as refused:  # a subsample: the full fit says the same
        OptimalVelocityModel.fit(obs["spacing"], obs["speed"], obs["acceleration"], max_samples=5_000)
    assert "at its bound 0.05" in str(refused.value) and "below the car length" in str(refused.value)
