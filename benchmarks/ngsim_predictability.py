"""How much of NGSIM US-101's future the data on hand can tell: RMSE of direct least-squares predictors.

    python benchmarks/ngsim_predictability.py [--quick] [--raw DIR] [--epochs 60]

Issue 7 asks for SWIFT at <= 0.6 x constant velocity (CV) at 5 s. This script measures what a predictor
trained for exactly that metric reaches on the same windows (the shipped configuration ngsim: 3 s history, 5 s future
at 5 Hz, split 70/10/20 by vehicle): an MLP fitted by mean squared error (whose optimum is the conditional
mean, the RMSE-optimal prediction) to the offsets from CV, given (a) the target's own history and (b) that
plus the nearest ``--neighbours`` agents' states at t0 relative to the target. The epoch with the best
validation RMSE at 5 s is scored on the test split. If (b) ends near CV, the future is not in these
inputs, whatever the model. Also prints how many agents a scene holds. Writes ngsim_predictability.json.
"""

from __future__ import annotations

import torch
from torch import nn
from torch_geometric.loader import DataLoader
from torch_geometric.utils import to_dense_batch

from swift_pyg.config import dataset_from_config, load_config
from swift_pyg.models.prediction import FEATURE_SCALE, extrapolate
from swift_pyg.protocol import HIGHWAY

from _common import ngsim_parser, table, write

HORIZONS = [i + 1 for i in HIGHWAY.rmse_indices()]  # future steps of the protocol's horizons


def arrays(dataset, neighbours: int) -> dict:
    """Features, CV offsets and CV predictions of every target window of ``dataset``."""
    data = next(iter(DataLoader(dataset, batch_size=len(dataset))))
    target = data.target_mask
    last = data.x[:, -1]  # [N, 4] state at t0, scene frame
    dense, valid = to_dense_batch(last, data.batch)  # [B, M, 4]
    rel = dense - last[target][:, None]
    targets = torch.nonzero(target).squeeze(1)
    assert len(targets) == len(dense), "one target per NGSIM window"
    distance = rel[..., :2].norm(dim=-1).masked_fill(~valid, float("inf"))
    distance[torch.arange(len(dense)), targets - data.ptr[:-1]] = float("inf")  # not the target itself
    order = distance.argsort(1)[:, :neighbours]
    near = torch.gather(rel, 1, order[..., None].expand(-1, -1, 4))
    seen = torch.gather(distance, 1, order).isfinite()
    near = torch.cat((near * seen[..., None], seen[..., None].float()), -1)
    near = nn.functional.pad(near, (0, 0, 0, neighbours - near.size(1)))
    history = data.x[target] * data.x_mask[target, :, None]
    cv = extrapolate(data.pos[target], data.x[target, -1, 2:4], data.dt, data.y.size(1))
    return {
        "own": history.flatten(1) / FEATURE_SCALE,
        "with_neighbours": torch.cat((history.flatten(1), near.flatten(1)), -1) / FEATURE_SCALE,
        "offset": data.y[target] - cv,
        "cv": cv,
        "y": data.y[target],
        "y_mask": data.y_mask[target],
        "agents": torch.bincount(data.batch).float(),
    }


def rmse(prediction, y, mask) -> list[float]:
    error = ((prediction - y) ** 2).sum(-1)
    return [error[:, s - 1][mask[:, s - 1]].mean().sqrt().item() for s in HORIZONS]


def fit(train: dict, val: dict, test: dict, features: str, epochs: int, seed: int = 0) -> list[float]:
    """Test RMSE at 1..5 s of an MLP fitted by MSE, at the epoch of best validation RMSE at 5 s."""
    torch.manual_seed(seed)
    x = train[features]
    net = nn.Sequential(
        nn.Linear(x.size(1), 256), nn.GELU(), nn.Linear(256, 256), nn.GELU(), nn.Linear(256, train["offset"][0].numel())
    )
    optimizer = torch.optim.AdamW(net.parameters(), lr=1e-3, weight_decay=1e-2)

    def score(split):
        return rmse(split["cv"] + net(split[features]).view_as(split["cv"]), split["y"], split["y_mask"])

    best, result = float("inf"), None
    for _ in range(epochs):
        for idx in torch.randperm(len(x)).split(128):
            residual = (net(x[idx]).view_as(train["offset"][idx]) - train["offset"][idx]) ** 2
            loss = (residual.sum(-1) * train["y_mask"][idx]).sum() / train["y_mask"][idx].sum()
            optimizer.zero_grad()
            loss.backward()
            optimizer.step()
        with torch.no_grad():
            at_5s = score(val)[-1]
            if at_5s < best:
                best, result = at_5s, score(test)
    return result


def main():
    p = ngsim_parser(__doc__)
    p.add_argument("--epochs", type=int, default=60)
    p.add_argument("--neighbours", type=int, default=8)
    args = p.parse_args()
    epochs = 3 if args.quick else args.epochs
    config = load_config("ngsim", [f"data.raw={args.raw}", f"data.root={args.root}"])
    splits = {
        name: arrays(dataset_from_config(config, name, log=False), args.neighbours) for name in ("train", "val", "test")
    }
    test = splits["test"]
    results = {"constant_velocity": rmse(test["cv"], test["y"], test["y_mask"])}
    for features in ("own", "with_neighbours"):
        results[f"mlp_{features}"] = fit(splits["train"], splits["val"], test, features, epochs)
    cv5 = results["constant_velocity"][-1]
    rows = [
        {
            "predictor": name,
            **{f"RMSE {h} s": f"{v:.2f}" for h, v in zip(HIGHWAY.rmse_horizons, r)},
            "5 s / CV": f"{r[-1] / cv5:.2f}",
        }
        for name, r in results.items()
    ]
    print(table(rows, list(rows[0])))
    agents = test["agents"]
    print(
        f"test windows {len(test['y'])}; agents per scene: mean {agents.mean():.2f}, "
        f"share with the target alone {(agents == 1).float().mean():.2f}; 0.6 x CV at 5 s = {0.6 * cv5:.2f} m"
    )
    write(
        __file__,
        args.out,
        {
            "rmse": results,
            "n_test_windows": len(test["y"]),
            "epochs": epochs,
            "agents_per_scene_mean": agents.mean().item(),
            "single_agent_share": (agents == 1).float().mean().item(),
            "quick": args.quick,
        },
    )


if __name__ == "__main__":
    main()
