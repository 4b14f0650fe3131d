"""The attention kernels' share of SWIFT's model step, for paired before / after runs of two checkouts:

    PYTHONPATH=<checkout> python operator_shares.py DATA_ROOT

SWIFT's step (forward, loss, backward, AdamW at learning rate 0) on 10 training batches of the accuracy set (after
3 warm-up batches; ``DATA_ROOT`` the set's ``data.root``), two threads, under ``torch.profiler``: self CPU time
per step in all, in the fused attention kernels and in the matrix products (which the change left alone, so that
the ratio of the two is free of the machine's drift between runs).
"""

import sys

import torch
from torch.profiler import profile

import swift_pyg
from swift_pyg.config import load_config
from swift_pyg.train.data import TrajectoryDataModule
from swift_pyg.train.fit import build_module

DATA = ["data.options.minutes=8", "data.window.stride_sec=2.0", "data.options.drivers=null", "data.seed=0"]


def main(root: str) -> None:
    torch.set_num_threads(2)
    config = load_config(["sim"], [*DATA, f"data.root={root}"])
    data = TrajectoryDataModule(config)
    data.prepare_data()
    data.setup()
    loader = iter(data.train_dataloader())
    batches = [next(loader) for _ in range(13)]
    torch.manual_seed(0)
    model = build_module(config).model
    optimizer = torch.optim.AdamW(model.parameters(), lr=0.0)

    def step(batch):
        loss = model.loss(batch, model(batch))["total"]
        optimizer.zero_grad()
        loss.backward()
        optimizer.step()

    for batch in batches[:3]:
        step(batch)
    with profile() as prof:
        for batch in batches[3:]:
            step(batch)
    ms = {e.key: e.self_cpu_time_total / 1e3 / 10 for e in prof.key_averages()}
    total = sum(ms.values())
    attention = sum(v for k, v in ms.items() if k.startswith("swift_pyg::attention_"))
    products = ms.get("aten::mm", 0.0) + ms.get("aten::addmm", 0.0)
    print(
        f"{swift_pyg.__file__}: {total:.1f} ms per step, attention kernels {attention:.1f} "
        f"({100 * attention / total:.1f} %), mm + addmm {products:.1f}, attention / mm {attention / products:.3f}"
    )


if __name__ == "__main__":
    main(sys.argv[1])
