import numpy as np
import pytest

from swift_pyg.viz.backend import subplots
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
    fig, ax = subplots()
    draw_prediction(ax, *scene(width, height))
    assert (ax.get_aspect() == "auto") == stretched
    assert ("stretched" in ax.get_ylabel()) == stretched


def test_writing_a_plot_leaves_the_callers_backend_and_figures_alone(tmp_path):
    """A notebook's backend is its own: the package's plots never switch it, and leave no pyplot figure open."""
    import matplotlib
    import matplotlib.pyplot as plt

    from swift_pyg.viz.prediction import plot_prediction

    before = matplotlib.get_backend()
    plt.switch_backend("svg")
    try:
        plot_prediction(tmp_path / "p.png", *scene(60.0, 40.0))
        assert (tmp_path / "p.png").stat().st_size > 0
        assert matplotlib.get_backend() == "svg" and not plt.get_fignums()
    finally:
        plt.switch_backend(before)
