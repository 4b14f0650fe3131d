import numpy as np
import pytest

from swift_pyg.viz.backend import pyplot
from swift_pyg.viz.prediction import MAX_ASPECT, draw_prediction


def scene(width: float, height: float, n: int = 3, steps: int = 5, modes: int = 2):
    """Agents spread over ``width`` x ``height`` metres, moving along x."""
    rng = np.random.default_rng(0)
    start = rng.uniform((0, 0), (width / 2, height), (n, 1, 2))
    history = start + np.linspace(0, 1, steps)[None, :, None] * [[width / 4, 0]]
    future = history[:, -1:] + np.linspace(0, 1, steps)[None, :, None] * [[width / 4, 0]]
    trajectory = np.repeat(future[:, None], modes, 1)
    prob = np.full((n, modes), 1 / modes)
    mask = np.ones((n, steps), bool)
    return history, mask, trajectory, prob, np.ones(n, bool), future, mask


@pytest.mark.parametrize("width, height, stretched", [(300.0, 12.0, True), (60.0, 40.0, False)])
def test_highway_scenes_stretch_the_lateral_axis(width, height, stretched):
    """A highway scene is many times wider than high: to scale its lanes collapse to one line, so the y axis is
    stretched and says so; a compact scene (an intersection) stays to scale."""
    assert (width > MAX_ASPECT * height) == stretched
    plt = pyplot()
    fig, ax = plt.subplots()
    draw_prediction(ax, *scene(width, height))
    assert (ax.get_aspect() == "auto") == stretched
    assert ("stretched" in ax.get_ylabel()) == stretched
    plt.close(fig)
