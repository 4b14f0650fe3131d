import pytest

from swift_pyg.train import TrajectoryModule


def test_the_protocol_sets_horizon_metrics_and_loss():
    assert TrajectoryModule("lstm", {}).protocol.rmse_horizons == (1, 2, 3, 4, 5)
    short = TrajectoryModule("lstm", {}, protocol={"name": "highway", "fut_sec": 3})
    assert short.protocol.rmse_horizons == (1, 2, 3) and short.model.horizon == 15
    module = TrajectoryModule(
        "swift", {"hidden": 8, "heads": 2, "modes": 2}, protocol="nuscenes", graph={"varphi": 2.0}
    )
    assert module.model.config.horizon == 12 and module.hparams.model == "swift"
    assert module.model.config.protocol == "nuscenes" and module.model.config.loss_weights == (1.0, 0.3, 0.3)
    assert module.model.graph.varphi == 2.0 and set(module.metrics["val"]) == {"min_ade_5", "min_ade_1", "min_fde_1"}
    with pytest.raises(ValueError, match="future steps"):
        TrajectoryModule("lstm", {"horizon": 30})
    with pytest.raises(TypeError):
        TrajectoryModule("lstm", {"depth": 3})
