"""Train SWIFT on raw NGSIM trajectory files (US-101 / I-80 .txt, or the data portal's CSV).

    python examples/train_ngsim.py --raw ../shared/data/ngsim/us101 --out runs/ngsim [--minutes 10]

The same as `swift-pyg train --config configs/ngsim.yaml --out runs/ngsim data.raw=...`, from Python: the
dataset is cut into 8 s scenes (3 s history, 5 s future at 5 Hz), labelled by flow regime and given E_op
(cached under data/ngsim), split 70/10/20 by vehicle; then it trains, tests, and prints RMSE at 1-5 s.
"""

import argparse
from pathlib import Path

from swift_pyg.config import load_config
from swift_pyg.train import train

parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
parser.add_argument("--raw", required=True, help="folder of raw NGSIM files")
parser.add_argument("--out", default="runs/ngsim")
parser.add_argument("--minutes", type=float, default=10.0, help="training time budget")
parser.add_argument("--devices", type=int, default=1, help="processes (DDP on CPU) or GPUs")
args = parser.parse_args()

config = load_config(
    Path(__file__).resolve().parents[1] / "configs" / "ngsim.yaml",
    [
        f"data.raw={args.raw}",
        f"trainer.devices={args.devices}",
        "trainer.max_epochs=10",
        f"trainer.max_time=00:00:{int(args.minutes):02d}:00",
    ],
)
summary = train(config, args.out)
test = summary["test"]
print("test RMSE (m): " + ", ".join(f"{h} s {test[f'test_rmse_{h}s']:.2f}" for h in range(1, 6)))
