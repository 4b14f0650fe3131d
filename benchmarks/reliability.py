"""Bad input and faults, counted: every test marked ``@pytest.mark.reliability(group, outcome)`` is a case (each
parametrisation one), run here, and tallied by group and by what the package does with it.

    python benchmarks/reliability.py [--groups "stale caches,hangs"] [--workers 2]

A case that passes does what its marker says: a **clear error** (one line naming the file, the row, the field or
the key), a **counted skip** (the loader leaves the input out and its report counts it) or **handled** (the right
result without an error: a cache rebuilt, a run resumed bit-identical, a hung build stopped, nothing written where
the user did not say). A case that fails is a traceback or a silent wrong result, named with its failure; one
skipped (real data absent) was not tried. The cases are the tests' inputs, made small, so the count reruns with
the suite; the groups are those of the reliability issue's probe.
"""

from __future__ import annotations

import json
import os
import re
import subprocess
import sys
import tempfile
from pathlib import Path

from swift_pyg.report_io import markdown_table

from _common import REPO, parser, write

GROUPS = ("stale caches", "code in a file", "resume and checkpoints", "windows and ranges", "hangs",
          "silent acceptance", "side effects", "values")  # fmt: skip
OUTCOMES = ("clear error", "counted skip", "handled")

#: A pytest plugin for the child pytest: the workers put each marked case's group and outcome on its reports
#: (``user_properties`` travel to pytest-xdist's controller), which writes every case's result as JSON.
PLUGIN = """
import json, os

CASES = {}

def pytest_collection_modifyitems(config, items):
    groups, kept = json.loads(os.environ["RELIABILITY_GROUPS"]), []
    for item in items:
        mark = item.get_closest_marker("reliability")
        if mark is not None and mark.args[0] in groups:
            item.user_properties.append(("reliability", list(mark.args)))
            kept.append(item)
    config.hook.pytest_deselected(items=[item for item in items if item not in kept])
    items[:] = kept

def pytest_runtest_logreport(report):
    marked = dict(report.user_properties).get("reliability")
    if marked is None:
        return
    case = CASES.setdefault(report.nodeid, {"group": marked[0], "outcome": marked[1], "result": "passed"})
    if report.skipped:
        case["result"], case["why"] = "not tried", str(report.longrepr[-1])
    elif report.failed:
        case["result"], case["why"] = "failed", report.longreprtext.strip().splitlines()[-1][:300]

def pytest_sessionfinish(session):
    if not hasattr(session.config, "workerinput"):  # the controller (or the only process)
        with open(os.environ["RELIABILITY_OUT"], "w") as f:
            json.dump(CASES, f)
"""


def marked_files(groups: list[str]) -> list[Path]:
    """The test files that mark a case of one of ``groups`` (the child pytest collects these alone: importing every
    test module takes longer than a group's cases)."""
    marker = re.compile(r"reliability\(\s*[\"'](" + "|".join(map(re.escape, groups)) + r")[\"']")
    return [path for path in sorted((REPO / "tests").rglob("test_*.py")) if marker.search(path.read_text())]


def run_cases(groups: list[str], workers: int) -> dict:
    """Run the marked tests of ``groups`` (pytest, ``workers`` processes) and return each one's case: its group,
    outcome and result."""
    with tempfile.TemporaryDirectory() as folder:
        (Path(folder) / "reliability_tally.py").write_text(PLUGIN)
        out = Path(folder) / "cases.json"
        command = [sys.executable, "-m", "pytest", "-q", "-p", "reliability_tally", "-p", "no:cacheprovider",
                   "-m", "reliability", *map(str, marked_files(groups))]  # fmt: skip
        command += ["-n", str(workers), "--dist", "loadfile"] if workers > 1 else []
        env = {
            **os.environ,
            "PYTHONPATH": folder,
            "RELIABILITY_OUT": str(out),
            "RELIABILITY_GROUPS": json.dumps(groups),
        }
        run = subprocess.run(command, cwd=REPO, env=env, capture_output=True, text=True, timeout=3600)
        if not out.is_file():
            raise SystemExit(f"reliability: pytest wrote no cases:\n{run.stdout[-2000:]}{run.stderr[-2000:]}")
        return json.loads(out.read_text())


def tally(cases: dict, groups: list[str]) -> tuple[list[str], list[list]]:
    """The table's columns and rows: per group (then all), the cases tried and what became of them."""
    columns = ["group", "tried", *OUTCOMES, "failed (traceback or silent)", "not tried"]
    rows = []
    for group in [*groups, "all"]:
        mine = [c for c in cases.values() if group in ("all", c["group"])]
        passed = [c for c in mine if c["result"] == "passed"]
        failed = sum(c["result"] == "failed" for c in mine)
        rows.append([group, len(passed) + failed, *(sum(c["outcome"] == o for c in passed) for o in OUTCOMES),
                     failed, len(mine) - len(passed) - failed])  # fmt: skip
    return columns, rows


def main():
    p = parser(__doc__)
    p.add_argument("--groups", default=",".join(GROUPS), help="groups of cases, comma-separated")
    p.add_argument("--workers", type=int, default=2, help="pytest worker processes (pytest-xdist)")
    args = p.parse_args()
    groups = [g.strip() for g in args.groups.split(",")]
    unknown = sorted(set(groups) - set(GROUPS))
    if unknown:
        p.error(f"unknown groups {unknown}; one of {list(GROUPS)}")
    cases = run_cases(groups, args.workers)
    bad = sorted(k for k, c in cases.items() if c["outcome"] not in OUTCOMES)
    if bad:
        raise SystemExit(f"reliability: markers with an unknown outcome: {bad}")
    columns, rows = tally(cases, groups)
    failures = [f"- {k}: {c['why']}" for k, c in sorted(cases.items()) if c["result"] == "failed"]
    text = markdown_table(columns, rows) + "\n\n" + ("\n".join(failures) if failures else "No case failed.")
    print(text)
    by_group = {row[0]: dict(zip(columns[1:], row[1:])) for row in rows}
    write(__file__, args.out, {"by_group": by_group, "cases": cases}, text)


if __name__ == "__main__":
    main()
