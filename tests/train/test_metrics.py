import torch

from swift_pyg.metrics import min_ade, min_fde, rmse_per_step
from swift_pyg.train import HorizonRMSE, MinADE, MinFDE


def test_metrics_accumulated_over_batches_equal_the_functional_metrics_at_once():
    g = torch.Generator().manual_seed(0)
    pred, prob = torch.randn(40, 3, 25, 2, generator=g), torch.rand(40, 3, generator=g).softmax(-1)
    y = torch.randn(40, 25, 2, generator=g)
    y_mask = torch.rand(40, 25, generator=g) > 0.2
    metrics = [HorizonRMSE(25, (1, 2, 3, 4, 5), 5.0), MinADE(), MinFDE()]
    for chunk in torch.arange(40).split(7):
        for m in metrics:
            m.update(pred[chunk], prob[chunk], y[chunk], y_mask[chunk])
    best = pred[torch.arange(40), prob.argmax(-1)]
    assert torch.allclose(metrics[0].compute().float(), rmse_per_step(best, y, y_mask)[[4, 9, 14, 19, 24]])
    assert torch.allclose(metrics[1].compute().float(), min_ade(pred, y, y_mask))
    assert torch.allclose(metrics[2].compute().float(), min_fde(pred, y, y_mask))


def test_each_protocol_reports_its_metrics():
    from swift_pyg.protocol import HIGHWAY, NUSCENES
    from swift_pyg.train.metrics import trajectory_metrics

    assert set(trajectory_metrics(HIGHWAY)) == {"rmse", "min_ade", "min_fde"}
    nusc = trajectory_metrics(NUSCENES)
    assert set(nusc) == {"min_ade_5", "min_ade_1", "min_fde_1"} and nusc["min_ade_5"].k == 5
