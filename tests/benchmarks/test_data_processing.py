"""benchmarks/data_processing.py --quick end to end: every stage of a simulated dataset's build timed."""

import json

from swift_pyg.data import recording

from .scripts import run_script


def test_quick_run_times_every_stage_of_the_build(tmp_path):
    cut = recording.cut_windows
    out = run_script("data_processing.py", "--quick", "--repeats", "1", "--out", str(tmp_path))
    sim = json.loads((tmp_path / "data_processing.json").read_text())["datasets"]["sim"]
    seconds = sim["seconds"]
    assert sim["scenes"] > 0 and all(seconds[s] > 0 for s in ("simulate", "read", "cut windows", "to Data",
                                                              "pre-transform", "collate and save"))  # fmt: skip
    assert abs(sum(seconds.values()) - sim["total"]) < 1e-6
    assert recording.cut_windows is cut  # the clock's patches are undone
    assert "| sim |" in out
