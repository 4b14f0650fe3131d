"""How much of a dataset's future its windows tell, whatever the model: constant velocity (CV), MLPs fitted by
least squares to the offsets from CV, and the spread of the real departure from CV.

An MLP fitted by mean squared error approaches the conditional mean, the RMSE-optimal prediction from its inputs:
given (a) the scored agent's own history (``mlp_own``) and (b) that plus its nearest ``neighbours`` agents' states
at t0 relative to it (``mlp_with_neighbours``). Where (b) ends near CV, the future is not in these inputs. The
departure spread is the standard deviation of the real future's departure from CV along the scene's heading
(:func:`swift_pyg.metrics.departure_result`, the quantity the sim-to-real table compares models' departures
with). The same numbers on simulated and on real windows cut the same way say whether the simulator's traffic is
as hard to predict as the real one.
"""

from __future__ import annotations

import copy

import torch
from torch import Tensor, nn
from torch_geometric.loader import DataLoader

from ..metrics import departure_result, departure_sums, rmse_per_step
from ..models.baselines import nearest_states
from ..models.prediction import FEATURE_SCALE, extrapolate
from ..protocol import Protocol

#: The predictors :func:`predictability` scores, in its table's order.
PREDICTORS = ("constant_velocity", "mlp_own", "mlp_with_neighbours")


def target_arrays(dataset, neighbours: int = 8, batch_size: int = 1024) -> dict[str, Tensor]:
    """Per scored agent of ``dataset``: its history (``own``), that with its ``neighbours`` nearest agents' states
    at t0 relative to its own (``with_neighbours``; missing ones zero with a flag), the CV prediction ``cv``, the
    future ``y`` / ``y_mask`` and its offset from CV; ``agents``: the agents of every scene."""
    parts: dict[str, list[Tensor]] = {}
    for data in DataLoader(dataset, batch_size=batch_size):
        targets = data.target_mask.nonzero().squeeze(1)
        scene = data.batch[targets]
        near = nearest_states(data.x[:, -1, :4], data.batch, neighbours)[targets]  # [T, k, 5] relative, flagged
        history = (data.x[targets, :, :4] * data.x_mask[targets, :, None]).flatten(1)
        cv = extrapolate(data.pos[targets], data.x[targets, -1, 2:4], data.dt, data.y.size(1), scene)
        arrays = {
            "own": history / FEATURE_SCALE,
            "with_neighbours": torch.cat((history, near.flatten(1)), -1) / FEATURE_SCALE,
            "offset": data.y[targets] - cv,
            "cv": cv,
            "y": data.y[targets],
            "y_mask": data.y_mask[targets],
            "agents": torch.bincount(data.batch).float(),
        }
        for name, value in arrays.items():
            parts.setdefault(name, []).append(value)
    if not parts:
        raise ValueError("target_arrays: the dataset holds no scene")
    return {name: torch.cat(values) for name, values in parts.items()}


def horizon_rmse(prediction: Tensor, arrays: dict, steps: list[int]) -> list[float]:
    """RMSE (m) of ``[T, S, 2]`` predictions at the future ``steps`` (indices)."""
    return rmse_per_step(prediction, arrays["y"], arrays["y_mask"])[steps].tolist()


def mlp_prediction(net: nn.Module, arrays: dict, features: str) -> Tensor:
    """The prediction ``[T, S, 2]`` of an offset MLP (:func:`fit_offset_mlp`): CV plus its offsets."""
    return arrays["cv"] + net(arrays[features]).view_as(arrays["cv"])


def fit_offset_mlp(splits: dict, features: str, steps: list[int], epochs: int, seed: int = 0) -> nn.Module:
    """An MLP fitted by MSE to the offsets from CV on ``splits["train"]``, with its weights of the epoch of the
    best validation RMSE at the last of ``steps``."""
    torch.manual_seed(seed)
    train = splits["train"]
    x, offset, mask = train[features], train["offset"], train["y_mask"]
    net = nn.Sequential(nn.Linear(x.size(1), 256), nn.GELU(), nn.Linear(256, 256), nn.GELU(),
                        nn.Linear(256, offset[0].numel()))  # fmt: skip
    optimizer = torch.optim.AdamW(net.parameters(), lr=1e-3, weight_decay=1e-2)
    best, weights = float("inf"), None
    for _ in range(epochs):
        for idx in torch.randperm(len(x)).split(128):
            residual = (net(x[idx]).view_as(offset[idx]) - offset[idx]) ** 2
            loss = (residual.sum(-1) * mask[idx]).sum() / mask[idx].sum().clamp(min=1)
            optimizer.zero_grad()
            loss.backward()
            optimizer.step()
        with torch.no_grad():
            last = horizon_rmse(mlp_prediction(net, splits["val"], features), splits["val"], steps)[-1]
        if last < best:
            best, weights = last, copy.deepcopy(net.state_dict())
    net.load_state_dict(weights)
    return net.eval()


def scores(arrays: dict, predictions: dict[str, Tensor], steps: list[int]) -> dict:
    """On the windows of ``arrays``: every prediction's RMSE at ``steps``, the departure of every prediction but
    CV's from CV at the last of them (its spread and its correlation with the real one,
    :func:`~swift_pyg.metrics.departure_result`), the real departure's spread at each step, and the targets."""
    cv, y, mask = arrays["cv"], arrays["y"], arrays["y_mask"]
    departing = {name: p for name, p in predictions.items() if name != "constant_velocity"}
    return {
        "rmse": {name: horizon_rmse(p, arrays, steps) for name, p in predictions.items()},
        "departure": {
            name: departure_result(departure_sums(p, cv, y, mask, steps[-1])) for name, p in departing.items()
        },
        "departure_std": [departure_result(departure_sums(cv, cv, y, mask, s))["real_std"] for s in steps],
        "test_targets": len(y),
    }


def predictability(
    splits: dict, protocol: Protocol, neighbours: int = 8, epochs: int = 60, seed: int = 0, transfer: dict | None = None
) -> dict:
    """For datasets ``splits`` (``train`` / ``val`` / ``test``) cut by ``protocol``: on the test split
    (:func:`scores`) the RMSE at its horizons of every :data:`PREDICTORS` entry, the MLPs' departures from CV at the
    last horizon, the real departure's spread from CV (``departure_std``, m), the test targets and the agents per
    scene. ``transfer`` (name -> dataset): other windows cut by the same protocol, real ones say, on which the MLPs
    fitted here are scored too (``transfer[name]``, as the test split): what a predictor fitted on these windows
    keeps elsewhere."""
    arrays = {name: target_arrays(dataset, neighbours) for name, dataset in splits.items()}
    others = {name: target_arrays(dataset, neighbours) for name, dataset in (transfer or {}).items()}
    steps = protocol.rmse_indices()
    nets = {f"mlp_{features}": (features, fit_offset_mlp(arrays, features, steps, epochs, seed))
            for features in ("own", "with_neighbours")}  # fmt: skip

    def scored(windows: dict) -> dict:
        with torch.no_grad():
            fitted = {name: mlp_prediction(net, windows, features) for name, (features, net) in nets.items()}
        return scores(windows, {"constant_velocity": windows["cv"], **fitted}, steps)

    agents = arrays["test"]["agents"]
    return {
        "horizons_s": list(protocol.rmse_horizons),
        **scored(arrays["test"]),
        "agents_per_scene": agents.mean().item(),
        "single_agent_share": (agents == 1).float().mean().item(),
        "epochs": epochs,
        "neighbours": neighbours,
        "transfer": {name: scored(windows) for name, windows in others.items()},
    }
