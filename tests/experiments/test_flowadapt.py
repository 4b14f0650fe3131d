"""The alpha / beta / gamma grid: its values, the optimal ranges, the fixed parameters reaching the model."""

import numpy as np
import pytest

from swift_pyg.experiments.flowadapt import grid_values, optimal_ranges


def test_grid_values():
    assert grid_values(0.2) == [0.1, 0.3, 0.5, 0.7, 0.9]
    assert grid_values(0.1) == [0.1, 0.2, 0.3, 0.4, 0.5, 0.6, 0.7, 0.8, 0.9]
    with pytest.raises(ValueError, match="grid step"):
        grid_values(0.0)


def test_optimal_ranges_hold_the_values_near_the_best():
    values = [0.1, 0.5, 0.9]
    e = np.full((3, 3, 3), 10.0)
    e[2, 0, 1] = 5.0  # the best: alpha 0.9, beta 0.1, gamma 0.5
    e[1, 0, 1] = 5.02  # alpha 0.5 is within 1 % of it
    ranges = optimal_ranges({"free": e}, values, tolerance=0.01)["free"]
    assert ranges["best"] == {"alpha": 0.9, "beta": 0.1, "gamma": 0.5} and ranges["error"] == 5.0
    assert ranges["ranges"] == {"alpha": [0.5, 0.9], "beta": [0.1, 0.1], "gamma": [0.5, 0.5]}
