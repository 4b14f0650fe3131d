import pytest

from swift_pyg.train import TrajectoryModule


def test_the_protocol_sets_horizon_metrics_and_loss():
    assert TrajectoryModule("lstm", {}).protocol.rmse_horizons == (1, 2, 3, 4, 5)
    short = TrajectoryModule("lstm", {}, protocol={"name": "highway", "fut_sec": 3})
    assert short.protocol.rmse_horizons == (1, 2, 3) and short.model.horizon == 15
    module = TrajectoryModule(
        "swift", {"architecture": {"hidden": 8, "heads": 2, "modes": 2}}, protocol="nuscenes", graph={"varphi": 2.0}
    )
    assert module.model.config.architecture.horizon == 12 and module.hparams.model == "swift"
    assert module.model.config.loss.protocol == "nuscenes" and module.model.config.loss.loss_weights == (1.0, 0.3, 0.3)
    assert module.model.graph.varphi == 2.0 and set(module.metrics["val"]) == {"min_ade_5", "min_ade_1", "min_fde_1"}
    with pytest.raises(ValueError, match="future steps"):
        TrajectoryModule("lstm", {"horizon": 30})
    with pytest.raises(TypeError):
        TrajectoryModule("lstm", {"depth": 3})


def test_warmup_plateau_warms_up_halves_on_plateaus_and_keeps_its_state():
    import torch

    from swift_pyg.train.module import WarmupPlateau

    f = WarmupPlateau(warm=4, patience=2)
    assert [f(s) for s in range(5)] == [0.25, 0.5, 0.75, 1.0, 1.0]
    for loss in (3.0, 2.0, 2.5, 2.1):  # two validations without improvement
        f.observe(loss)
    assert f(10) == 0.5
    f.observe(1.0)
    f.observe(1.5)
    assert f(10) == 0.5
    for _ in range(20):
        f.observe(5.0)
    assert f(10) == 0.01
    optimizer = torch.optim.SGD([torch.nn.Parameter(torch.zeros(1))], lr=1.0)
    saved = torch.optim.lr_scheduler.LambdaLR(optimizer, f).state_dict()
    restored = torch.optim.lr_scheduler.LambdaLR(optimizer, WarmupPlateau(warm=4))
    restored.load_state_dict(saved)
    assert restored.lr_lambdas[0].scale == 0.01 and restored.lr_lambdas[0].best == 1.0
