"""Evaluation of any model of :mod:`swift_pyg.models` (see :func:`~swift_pyg.models.modes`) under a protocol,
overall and per flow regime."""

from __future__ import annotations

import torch
from torch import Tensor
from torch_geometric.loader import DataLoader
from torch_geometric.utils import remove_self_loops
from tqdm.auto import tqdm

from ..data import FOLLOW_BATCH
from ..flow.statistics import REGIMES
from ..metrics import ade_fde_sums, departure_result, departure_sums, edges_in, most_probable, squared_error_sums
from ..protocol import HIGHWAY, Protocol, metric_name, resolve_protocol
from .threads import cpu_threads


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


GRAPH_FIELDS = ("edges_per_agent", "e_op_edges_per_agent", "precision", "recall", "alpha", "beta", "gamma")


def graph_counts(out, batch) -> Tensor | None:
    """Per scene of ``batch``, ``[B, 7]``: agents, interaction edges (E_le, or the radius graph; self-loops left
    out), E_op edges (``batch.edge_index``; 0 without it), edges in both, and the scene's alpha, beta, gamma.
    None for a model without an interaction graph."""
    if out.params is None:
        return None
    scene = batch.batch if getattr(batch, "batch", None) is not None else torch.zeros_like(batch.target_mask).long()
    size = out.params.size(0)

    def per_scene(edge_index: Tensor) -> tuple[Tensor, Tensor]:
        edge_index = remove_self_loops(edge_index)[0]
        return edge_index, torch.bincount(scene[edge_index[1]], minlength=size)

    learned, n_learned = per_scene(out.edge_index)
    if "edge_index" in batch:
        target, n_target = per_scene(batch.edge_index)
        hit = edges_in(learned, target, batch.num_nodes)
        n_hit = torch.bincount(scene[learned[1][hit]], minlength=size)
    else:
        n_target = n_hit = torch.zeros_like(n_learned)
    agents = torch.bincount(scene, minlength=size)
    return torch.cat((torch.stack((agents, n_learned, n_target, n_hit), 1).to(out.params), out.params[:, :3]), 1)


def graph_result(counts: Tensor) -> dict:
    """:data:`GRAPH_FIELDS` of the scenes' :func:`graph_counts` rows: edges per agent of the interaction graph and
    of E_op, the interaction graph's precision and recall against E_op (nan without E_op or without edges), and
    the mean alpha, beta, gamma over the scenes."""
    agents, learned, target, hit = counts[:, :4].sum(0).tolist()
    nan = float("nan")
    values = (learned / agents, target / agents, hit / learned if learned and target else nan,
              hit / target if target else nan, *counts[:, 4:].mean(0).tolist())  # fmt: skip
    return dict(zip(GRAPH_FIELDS, map(float, values)))


@torch.inference_mode()
def evaluate(
    model,
    dataset,
    protocol: str | dict | Protocol = HIGHWAY,
    batch_size: int = 256,
    device: str | torch.device | None = None,
    progress: bool = False,
    reference=None,
    threads: int | None = None,
) -> dict:
    """Masked metrics of ``model`` over the target agents of ``dataset`` (a PyG dataset or list of ``Data``),
    as the protocol (:mod:`swift_pyg.protocol`) reports them; the model decodes those agents alone
    (``model(batch, agents=batch.target_mask)``).

    Returns ``n_windows``, ``rmse`` (of the most probable mode at each of the protocol's horizons, listed in
    ``horizons_s``) and ``min_ade`` / ``min_fde`` over all modes, or ``min_ade_k`` / ``min_fde_k`` over the
    ``k`` most probable, for each k of the protocol; all in metres. A model with an interaction graph (SWIFT) adds
    ``graph`` (:func:`graph_result`: how dense its graph is and how it matches E_op). When the scenes carry
    ``regime`` (:class:`~swift_pyg.flow.FlowRegimeLabel`), the same per regime under ``per_regime`` (regimes
    without windows are left out). With a ``reference`` model (constant velocity, say), ``departure``
    (:func:`~swift_pyg.metrics.departure_result`): how far the most probable mode departs from the reference's
    along the heading at the protocol's last RMSE horizon, against how far the real future does, and how the two
    correlate. ``threads``: CPU intra-op threads while it runs (:func:`~.threads.resolve_threads`; None: auto).
    """
    protocol = resolve_protocol(protocol)
    device = torch.device(device or ("cuda" if torch.cuda.is_available() else "cpu"))
    model = model.to(device).eval()
    if reference is not None:
        reference = reference.to(device).eval()
        departures, step = 0, (protocol.rmse_indices() or [-1])[-1]
    overall, groups, graphs, regimes = _Sums(protocol), {}, [], []
    with cpu_threads(threads):
        loader = DataLoader(dataset, batch_size=batch_size, follow_batch=FOLLOW_BATCH)
        for batch in tqdm(loader, desc="evaluating", disable=not progress):
            batch = batch.to(device)
            if abs(float(batch.dt[0]) - protocol.dt) > 1e-6:
                raise ValueError(
                    f"evaluate: the scenes are sampled every {float(batch.dt[0]):g} s, the protocol "
                    f"{protocol.name!r} every {protocol.dt:g} s"
                )
            t = batch.target_mask
            out = model(batch, agents=t)  # the scored agents decoded
            counts = graph_counts(out, batch)
            if counts is not None:
                graphs.append(counts.cpu())
                regimes.append(batch.regime.view(-1).cpu() if "regime" in batch else None)
            pred, _, prob = out.of(t)
            scored = (pred, prob, batch.y[t], batch.y_mask[t])
            overall.add(*scored)
            if reference is not None:
                guess, _, guess_prob = reference(batch, agents=t).of(t)
                start = most_probable(guess, guess_prob)
                departures = departures + departure_sums(most_probable(*scored[:2]), start, *scored[2:], step)
            if "regime" in batch:
                regime = batch.regime.view(-1)[batch.batch[t]]
                for r in regime.unique().tolist():
                    chosen = regime == r
                    groups.setdefault(REGIMES[r], _Sums(protocol)).add(*(v[chosen] for v in scored))
    if not overall.windows:
        raise ValueError("evaluate: the dataset is empty")
    result = overall.result()
    if reference is not None:
        result["departure"] = departure_result(departures)
    if groups:
        result["per_regime"] = {name: groups[name].result() for name in REGIMES if name in groups}
    if graphs:
        graphs = torch.cat(graphs)
        result["graph"] = graph_result(graphs)
        if groups and all(r is not None for r in regimes):
            regimes = torch.cat(regimes)
            for name, entry in result["per_regime"].items():
                entry["graph"] = graph_result(graphs[regimes == REGIMES.index(name)])
    return result
