"""The reliability tally runs the marked cases of a group and counts what became of each."""

import json

from .scripts import run_script


def test_the_tally_counts_a_groups_cases_by_outcome(tmp_path):
    out = run_script("reliability.py", "--groups", "code in a file", "--workers", "1", "--out", tmp_path)
    assert "| code in a file | 2 | 2 | 0 | 0 | 0 | 0 |" in out and "No case failed." in out
    result = json.loads((tmp_path / "reliability.json").read_text())
    assert {c["group"] for c in result["cases"].values()} == {"code in a file"}
    assert result["by_group"]["all"]["tried"] == 2
