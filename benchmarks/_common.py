"""Shared helpers for the benchmark scripts: arguments, a printed table and the JSON result file."""
from __future__ import annotations

import argparse
import json
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]


def parser(description: str) -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(description=description)
    p.add_argument("--out", default=str(REPO / "benchmarks" / "results"), help="folder for <script>.json")
    p.add_argument("--quick", action="store_true", help="a small version that runs in well under a minute")
    return p


def ngsim_parser(description: str, root: str | None = str(REPO / "data" / "ngsim")) -> argparse.ArgumentParser:
    """:func:`parser` with ``--raw`` (NGSIM US-101 files, by default ``../shared/data``) and ``--root``."""
    p = parser(description)
    p.add_argument("--raw", default=str(REPO.parent / "shared" / "data" / "ngsim" / "us101"))
    p.add_argument("--root", default=root, help="dataset cache folder (if not given: " +
                   ("a temporary one)" if root is None else f"{root})"))
    return p


def table(rows: list[dict], columns: list[str]) -> str:
    cells = [[str(r[c]) for c in columns] for r in rows]
    widths = [max(len(c), *(len(row[i]) for row in cells)) for i, c in enumerate(columns)]
    line = lambda values: "  ".join(v.rjust(w) for v, w in zip(values, widths))  # noqa: E731
    return "\n".join([line(columns), line(["-" * w for w in widths])] + [line(row) for row in cells])


def write(script: str, out: str, result: dict) -> Path:
    folder = Path(out)
    folder.mkdir(parents=True, exist_ok=True)
    path = folder / f"{Path(script).stem}.json"
    path.write_text(json.dumps(result, indent=2))
    print(f"wrote {path}")
    return path
