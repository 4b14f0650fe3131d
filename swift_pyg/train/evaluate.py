"""Evaluation of any model that maps a PyG batch to ``(trajectories [N, K, T, 2], probabilities [N, K])``."""
from __future__ import annotations

import torch
from torch_geometric.loader import DataLoader
from tqdm.auto import tqdm

from ..metrics import ade_fde_sums, horizon_indices, most_probable, squared_error_sums

HIGHWAY_HORIZONS = (1, 2, 3, 4, 5)


@torch.no_grad()
def evaluate(model, dataset, horizons=HIGHWAY_HORIZONS, k: int | None = None, batch_size: int = 256,
             device: str | torch.device | None = None, progress: bool = False) -> dict:
    """Masked metrics of ``model`` over the target agents of ``dataset`` (a PyG dataset or list of ``Data``).

    Returns ``n_windows``, ``rmse`` (of the most probable mode at each horizon in seconds), ``min_ade``
    and ``min_fde`` (over the ``k`` most probable modes, all when ``None``), all in metres.
    """
    device = torch.device(device or ("cuda" if torch.cuda.is_available() else "cpu"))
    model = model.to(device).eval()
    sq = count = ade = fde = agents = 0
    windows, hz = 0, None
    for batch in tqdm(DataLoader(dataset, batch_size=batch_size), desc="evaluating", disable=not progress):
        batch = batch.to(device)
        hz = 1.0 / float(batch.dt[0]) if hz is None else hz
        pred, prob = model(batch)
        t = batch.target_mask
        s, c = squared_error_sums(most_probable(pred, prob)[t], batch.y[t], batch.y_mask[t])
        a, f, n = ade_fde_sums(pred[t], batch.y[t], batch.y_mask[t], prob[t], k)
        sq, count, ade, fde, agents = sq + s, count + c, ade + a, fde + f, agents + n
        windows += batch.num_graphs
    if not windows:
        raise ValueError("evaluate: the dataset is empty")
    rmse = (sq / count).sqrt()
    return {"n_windows": windows, "horizons_s": list(horizons),
            "rmse": [float(rmse[i]) for i in horizon_indices(horizons, hz)],
            "min_ade": float(ade / agents), "min_fde": float(fde / agents), "k": k}
