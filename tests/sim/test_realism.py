import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from swift_pyg.sim.realism import QUANTITIES, ks_distance, realism, trajectory_quantities
from tests.conftest import convoy_columns


@settings(max_examples=30, deadline=None)
@given(st.lists(st.floats(-50, 50), min_size=1, max_size=40), st.lists(st.floats(-50, 50), min_size=1, max_size=40))
def test_ks_distance_is_scipys(a, b):
    stats = pytest.importorskip("scipy.stats")
    assert ks_distance(np.array(a), np.array(b)) == pytest.approx(stats.ks_2samp(a, b).statistic)


def test_quantities_of_a_steady_convoy():
    columns = convoy_columns(n_vehicles=6, frames=120, speed=10.0, spacing=20.0, lanes=1)
    columns["Space_Headway"] = np.where(columns["Vehicle_ID"] < 6, 20.0, 0.0)
    q = trajectory_quantities(columns)
    np.testing.assert_allclose(q["speed"][np.isfinite(q["speed"])], 10.0)
    np.testing.assert_allclose(q["acceleration"][np.isfinite(q["acceleration"])], 0.0, atol=1e-9)
    np.testing.assert_allclose(q["jerk"][np.isfinite(q["jerk"])], 0.0, atol=1e-9)
    np.testing.assert_allclose(q["time_headway"][np.isfinite(q["time_headway"])], 2.0)
    assert not q["lane_change"].any()
    same = realism(q, q)
    assert all(same["ks"]["overall"][k] == 0.0 for k in QUANTITIES)
    assert same["fundamental_diagram"]["rms_speed_difference"] == 0.0


def test_smoothing_is_the_same_on_both_sides_so_noise_shows_as_distance():
    columns = convoy_columns(n_vehicles=6, frames=200, speed=10.0, spacing=20.0, lanes=1)
    columns["Space_Headway"] = np.full(len(columns["Vehicle_ID"]), 20.0)
    noisy = dict(columns, Local_Y=columns["Local_Y"] + np.random.default_rng(0).normal(0, 0.3, len(columns["Local_Y"])))
    clean, rough = trajectory_quantities(columns), trajectory_quantities(noisy)
    assert np.nanstd(rough["jerk"]) > 1.0 > np.nanstd(clean["jerk"])
    assert realism(clean, rough)["ks"]["overall"]["jerk"] > 0.5
