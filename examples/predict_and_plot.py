"""Predict one scene with a trained checkpoint and plot it: history, ground truth, K modes, the learned graph.

    python examples/predict_and_plot.py --checkpoint runs/sim/checkpoints/best.ckpt [--index 0] [--out scene.png]

Loads the model without Lightning's trainer (swift_pyg.checkpoint.load_model), takes a test scene of the
dataset the checkpoint was trained on, prints each target's modes with their probabilities (world frame)
and writes the plot.
"""

import argparse

from swift_pyg.checkpoint import load_model
from swift_pyg.config import dataset_from_config, protocol
from swift_pyg.workflows import plot_scene, predict_scene

parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
parser.add_argument("--checkpoint", required=True)
parser.add_argument("--index", type=int, default=0, help="scene of the test split")
parser.add_argument("--out", default="scene.png")
args = parser.parse_args()

model, hparams = load_model(args.checkpoint)
config = hparams["run_config"]
scene = dataset_from_config(config, "test", log=False)[args.index]
horizon = protocol(config).fut_sec  # the last predicted step, as the checkpoint's protocol has it
prediction, _ = predict_scene(model, scene)
for agent in prediction["agents"]:
    if agent["target"]:
        for mode in agent["modes"]:
            x, y = mode["trajectory"][-1]
            print(f"agent {agent['agent_id']}: p = {mode['probability']:.2f}, at +{horizon:g} s ({x:.1f}, {y:.1f}) m")
plot_scene(model, scene, args.out, title=f"{hparams['model']}, test scene {args.index}")
print(f"wrote {args.out}")
