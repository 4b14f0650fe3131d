import pytest

from swift_pyg.train import TrajectoryModule


def test_horizons_follow_the_predicted_future_and_models_are_named():
    assert TrajectoryModule("lstm", {}, horizon=25, dt=0.2).horizons == [1, 2, 3, 4, 5]
    assert TrajectoryModule("lstm", {}, horizon=15, dt=0.2).horizons == [1, 2, 3]
    assert TrajectoryModule("lstm", {}, horizon=4, dt=0.2).horizons == [0.8]
    module = TrajectoryModule("swift", {"hidden": 8, "heads": 2, "modes": 2}, horizon=10, dt=0.5)
    assert module.model.config.horizon == 10 and module.hparams.model == "swift"
    with pytest.raises(ValueError, match="future steps"):
        TrajectoryModule("lstm", {"horizon": 30}, horizon=25)
    with pytest.raises(TypeError):
        TrajectoryModule("lstm", {"depth": 3})
