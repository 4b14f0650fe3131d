import sys, time, torch
import swift_pyg
from torch.profiler import profile
from swift_pyg.config import load_config
from swift_pyg.train.data import TrajectoryDataModule
from swift_pyg.train.fit import build_module
torch.set_num_threads(2)
cfg = load_config(["sim"], ["data.options.minutes=8", "data.window.stride_sec=2.0", "data.options.drivers=null",
                            "data.seed=0", "data.root=/work/runs/convergence/data/base"])
dm = TrajectoryDataModule(cfg); dm.prepare_data(); dm.setup()
it = iter(dm.train_dataloader()); batches = [next(it) for _ in range(13)]
torch.manual_seed(0)
model = build_module(cfg).model
opt = torch.optim.AdamW(model.parameters(), lr=0.0)
def step(b):
    out = model(b); loss = model.loss(b, out)["total"]; opt.zero_grad(); loss.backward(); opt.step()
for b in batches[:3]: step(b)
with profile() as p:
    for b in batches[3:]: step(b)
ev = {e.key: e.self_cpu_time_total / 1e3 / 10 for e in p.key_averages()}
total = sum(ev.values())
att = sum(v for k, v in ev.items() if "attention_" in k and "swift_pyg" in k)
mm = ev.get("aten::mm", 0) + ev.get("aten::addmm", 0)
print(swift_pyg.__file__.split("/")[2], f"total {total:.1f} ms/step, attention kernels {att:.1f} ({100*att/total:.1f} %), mm+addmm {mm:.1f}, attention/mm {att/mm:.3f}")
