import subprocess
import sys

BLOCK_LIGHTNING = """
import sys
class Block:
    def find_spec(self, name, path=None, target=None):
        if name.split(".")[0] in ("lightning", "pytorch_lightning", "torchmetrics"):
            raise ImportError(f"{name} is blocked")
sys.meta_path.insert(0, Block())
import swift_pyg.nn, swift_pyg.models, swift_pyg.data, swift_pyg.smallworld, swift_pyg.flow, swift_pyg.cli
from swift_pyg.train import evaluate
print("ok")
"""


def test_layers_models_and_data_import_without_lightning():
    result = subprocess.run([sys.executable, "-c", BLOCK_LIGHTNING], capture_output=True, text=True)
    assert result.returncode == 0 and result.stdout.strip() == "ok", result.stderr
