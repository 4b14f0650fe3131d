"""Evaluation of any model of :mod:`swift_pyg.models` (see :func:`~swift_pyg.models.modes`), overall and
per flow regime."""
from __future__ import annotations

import torch
from torch import Tensor
from torch_geometric.loader import DataLoader
from tqdm.auto import tqdm

from ..flow.statistics import REGIMES
from ..metrics import ade_fde_sums, horizon_indices, most_probable, squared_error_sums
from ..models.prediction import modes

HIGHWAY_HORIZONS = (1, 2, 3, 4, 5)


class _Sums:
    """Sums and counts of one group of windows."""

    def __init__(self):
        self.squared = self.count = self.ade = self.fde = self.agents = 0
        self.windows = 0

    def add(self, pred: Tensor, prob: Tensor, y: Tensor, y_mask: Tensor, k: int | None) -> None:
        s, c = squared_error_sums(most_probable(pred, prob), y, y_mask)
        a, f, n = ade_fde_sums(pred, y, y_mask, prob, k)
        self.squared, self.count = self.squared + s, self.count + c
        self.ade, self.fde, self.agents = self.ade + a, self.fde + f, self.agents + n
        self.windows += pred.size(0)

    def result(self, index: list[int], horizons, k) -> dict:
        rmse = (self.squared / self.count).sqrt()
        return {"n_windows": self.windows, "horizons_s": list(horizons), "rmse": [float(rmse[i]) for i in index],
                "min_ade": float(self.ade / self.agents), "min_fde": float(self.fde / self.agents), "k": k}


@torch.inference_mode()
def evaluate(model, dataset, horizons=HIGHWAY_HORIZONS, k: int | None = None, batch_size: int = 256,
             device: str | torch.device | None = None, progress: bool = False) -> dict:
    """Masked metrics of ``model`` over the target agents of ``dataset`` (a PyG dataset or list of ``Data``).

    Returns ``n_windows``, ``rmse`` (of the most probable mode at each horizon in seconds that the future
    reaches, listed in ``horizons_s``), ``min_ade``
    and ``min_fde`` (over the ``k`` most probable modes, all when ``None``), all in metres, and, when the
    scenes carry ``regime`` (:class:`~swift_pyg.flow.FlowRegimeLabel`), the same per regime under
    ``per_regime`` (regimes without windows are left out).
    """
    device = torch.device(device or ("cuda" if torch.cuda.is_available() else "cpu"))
    model = model.to(device).eval()
    overall, groups, hz = _Sums(), {}, None
    for batch in tqdm(DataLoader(dataset, batch_size=batch_size), desc="evaluating", disable=not progress):
        batch = batch.to(device)
        hz = 1.0 / float(batch.dt[0]) if hz is None else hz
        pred, prob = modes(model(batch))
        t = batch.target_mask
        scored = (pred[t], prob[t], batch.y[t], batch.y_mask[t])
        overall.add(*scored, k)
        if "regime" in batch:
            regime = batch.regime.view(-1)[batch.batch[t]]
            for r in regime.unique().tolist():
                chosen = regime == r
                groups.setdefault(REGIMES[r], _Sums()).add(*(v[chosen] for v in scored), k)
    if not overall.windows:
        raise ValueError("evaluate: the dataset is empty")
    reached = [(h, i) for h, i in zip(horizons, horizon_indices(horizons, hz), strict=True) if i < overall.count.numel()]
    horizons, index = [h for h, _ in reached], [i for _, i in reached]
    result = overall.result(index, horizons, k)
    if groups:
        result["per_regime"] = {name: groups[name].result(index, horizons, k) for name in REGIMES if name in groups}
    return result
