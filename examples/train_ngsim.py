"""Train SWIFT on raw NGSIM trajectory files (US-101 / I-80 .txt, or the data portal's CSV).

    python examples/train_ngsim.py --raw ../shared/data/ngsim/us101 --out runs/ngsim [--minutes 10] [key=value ...]

The same as `swift-pyg train --config ngsim --out runs/ngsim data.raw=...`, from Python: the dataset is cut into
8 s scenes (3 s history, 5 s future at 5 Hz), labelled by flow regime and given E_op (cached in the dataset folder,
`--root`, by default the package's data folder: swift_pyg.config.resolve.data_home()), split 70/10/20 by vehicle;
then it trains for at most `--minutes`, tests, and prints RMSE at 1-5 s. Trailing `key.sub=value` pairs override
the configuration as on the command line (`trainer.limit_train_batches=20`, `model.config.ablations.pairwise=true`).
"""

import argparse

from swift_pyg.config import load_config, max_time
from swift_pyg.train import train

parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
parser.add_argument("--raw", required=True, help="folder of raw NGSIM files")
parser.add_argument("--out", default="runs/ngsim")
parser.add_argument("--root", default=None, help="dataset folder (the processed cache)")
parser.add_argument("--minutes", type=float, default=10.0, help="training time budget (wall clock)")
parser.add_argument("--epochs", type=int, default=10)
parser.add_argument("--devices", type=int, default=1, help="processes (DDP on CPU) or GPUs")
parser.add_argument("overrides", nargs="*", help="key.sub=value pairs overriding the configuration")
args = parser.parse_args()

overrides = [f"data.raw={args.raw}", f"trainer.devices={args.devices}", f"trainer.max_epochs={args.epochs}"]
overrides += [f"trainer.max_time={max_time(args.minutes)}"] + ([f"data.root={args.root}"] if args.root else [])
overrides += args.overrides
summary = train(load_config("ngsim", overrides), args.out)
test = summary["test"]
print("test RMSE (m): " + ", ".join(f"{h} s {test[f'test_rmse_{h}s']:.2f}" for h in range(1, 6)))
