"""Evaluation of any model of :mod:`swift_pyg.models` (see :func:`~swift_pyg.models.modes`) under a protocol,
overall and per flow regime."""

from __future__ import annotations

import torch
from torch import Tensor
from torch_geometric.loader import DataLoader
from tqdm.auto import tqdm

from ..data import FOLLOW_BATCH
from ..flow.statistics import REGIMES
from ..metrics import ade_fde_sums, most_probable, squared_error_sums
from ..models.prediction import modes
from ..protocol import HIGHWAY, Protocol, metric_name, resolve_protocol


class _Sums:
    """Sums and counts of one group of windows under a protocol."""

    def __init__(self, protocol: Protocol):
        self.protocol = protocol
        self.squared = self.count = self.agents = 0
        self.ade, self.fde = dict.fromkeys(protocol.ade_k, 0), dict.fromkeys(protocol.fde_k, 0)
        self.windows = 0

    def add(self, pred: Tensor, prob: Tensor, y: Tensor, y_mask: Tensor) -> None:
        s, c = squared_error_sums(most_probable(pred, prob), y, y_mask)
        self.squared, self.count = self.squared + s, self.count + c
        for k in set(self.ade) | set(self.fde):
            a, f, n = ade_fde_sums(pred, y, y_mask, prob, k)
            if k in self.ade:
                self.ade[k] = self.ade[k] + a
            if k in self.fde:
                self.fde[k] = self.fde[k] + f
        self.agents += n
        self.windows += pred.size(0)

    def result(self) -> dict:
        p = self.protocol
        rmse = (self.squared / self.count).sqrt() if p.rmse_horizons else []
        return {
            "n_windows": self.windows,
            "horizons_s": list(p.rmse_horizons),
            "rmse": [float(rmse[i]) for i in p.rmse_indices()],
            **{metric_name("min_ade", k): float(v / self.agents) for k, v in self.ade.items()},
            **{metric_name("min_fde", k): float(v / self.agents) for k, v in self.fde.items()},
        }


@torch.inference_mode()
def evaluate(
    model,
    dataset,
    protocol: str | dict | Protocol = HIGHWAY,
    batch_size: int = 256,
    device: str | torch.device | None = None,
    progress: bool = False,
) -> dict:
    """Masked metrics of ``model`` over the target agents of ``dataset`` (a PyG dataset or list of ``Data``),
    as the protocol (:mod:`swift_pyg.protocol`) reports them.

    Returns ``n_windows``, ``rmse`` (of the most probable mode at each of the protocol's horizons, listed in
    ``horizons_s``) and ``min_ade`` / ``min_fde`` over all modes, or ``min_ade_k`` / ``min_fde_k`` over the
    ``k`` most probable, for each k of the protocol; all in metres. When the scenes carry ``regime``
    (:class:`~swift_pyg.flow.FlowRegimeLabel`), the same per regime under ``per_regime`` (regimes without
    windows are left out).
    """
    protocol = resolve_protocol(protocol)
    device = torch.device(device or ("cuda" if torch.cuda.is_available() else "cpu"))
    model = model.to(device).eval()
    overall, groups = _Sums(protocol), {}
    for batch in tqdm(
        DataLoader(dataset, batch_size=batch_size, follow_batch=FOLLOW_BATCH), desc="evaluating", disable=not progress
    ):
        batch = batch.to(device)
        if abs(float(batch.dt[0]) - protocol.dt) > 1e-6:
            raise ValueError(
                f"evaluate: the scenes are sampled every {float(batch.dt[0]):g} s, the protocol "
                f"{protocol.name!r} every {protocol.dt:g} s"
            )
        pred, prob = modes(model(batch))
        t = batch.target_mask
        scored = (pred[t], prob[t], batch.y[t], batch.y_mask[t])
        overall.add(*scored)
        if "regime" in batch:
            regime = batch.regime.view(-1)[batch.batch[t]]
            for r in regime.unique().tolist():
                chosen = regime == r
                groups.setdefault(REGIMES[r], _Sums(protocol)).add(*(v[chosen] for v in scored))
    if not overall.windows:
        raise ValueError("evaluate: the dataset is empty")
    result = overall.result()
    if groups:
        result["per_regime"] = {name: groups[name].result() for name in REGIMES if name in groups}
    return result
