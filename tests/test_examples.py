"""The quick examples run as scripts (the NGSIM and checkpoint ones need real data or a trained run)."""

import subprocess
import sys
from pathlib import Path

import pytest

EXAMPLES = Path(__file__).resolve().parents[1] / "examples"


@pytest.mark.parametrize(
    "script, expected",
    [("interaction_layers.py", "gradient reaches the edge weights: True"), ("small_world_graph.py", "E_op (annealed)")],
)
def test_example_runs(script, expected):
    result = subprocess.run([sys.executable, str(EXAMPLES / script)], capture_output=True, text=True, timeout=300)
    assert result.returncode == 0, result.stderr
    assert expected in result.stdout
