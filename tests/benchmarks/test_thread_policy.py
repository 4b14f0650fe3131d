"""benchmarks/thread_policy.py --quick end to end: training steps timed alone, beside a job and alone again."""

import json

from .scripts import run_script, with_malloc_env


def test_quick_run_times_every_phase_beside_the_job(tmp_path, monkeypatch):
    with_malloc_env(monkeypatch)
    out = run_script("thread_policy.py", "--quick", "--policies", "auto,1", "--out", str(tmp_path),
                     "--work", str(tmp_path / "work"))  # fmt: skip
    result = json.loads((tmp_path / "thread_policy.json").read_text())
    assert result["data"] == "synthetic" and result["job_products_per_s_alone"] > 0
    for r in result["policies"].values():
        start, end = r["job_window_s"]
        assert 0 < start < end and r["job_products_per_s"] > 0
        for phase in r["phases"].values():
            assert phase["steps"] > 0 and phase["median_step_s"] > 0 and phase["steps_per_s"] > 0
            assert set(map(int, phase["threads"])) <= set(range(1, result["usable_cores"] + 1))
        assert sum(p["steps"] for p in r["phases"].values()) == len(r["steps"])
    assert set(result["policies"]["1"]["phases"]["beside the job"]["threads"]) == {"1"}
    assert "| auto | beside the job |" in out and (tmp_path / "thread_policy.png").is_file()
