"""benchmarks/realism.py --quick end to end."""

import json

import pytest

from .scripts import REPO
from .scripts import run_script as run

SHARED = REPO.parent / "shared" / "data"
needs_data = pytest.mark.skipif(not (SHARED / "commonroad").is_dir(), reason="needs ../shared/data")


@needs_data
def test_realism_quick_compares_both_simulators_with_the_real_data(tmp_path):
    out = run("realism.py", "--quick", "--out", str(tmp_path))
    result = json.loads((tmp_path / "realism.json").read_text())
    for side in ("simulator", "calibrated"):
        ks = result[side]["ks"]
        assert set(ks) == {"overall", "free", "synchronized", "congested"}
        assert all(0 <= v <= 1 for group in ks.values() for v in group.values() if v == v)
    assert (tmp_path / "realism.png").stat().st_size > 20_000
    assert "speed-density RMS" in out
