"""One writer for every report and benchmark: a result as JSON and its table as Markdown, side by side."""

from __future__ import annotations

import json
import math
from pathlib import Path


def markdown_table(header: list[str], rows: list[list]) -> str:
    """A Markdown table; floats with two decimals (``nan`` as a dash)."""

    def cell(value) -> str:
        if isinstance(value, float):
            return "–" if math.isnan(value) else f"{value:.2f}"
        return str(value)

    lines = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    lines += ["| " + " | ".join(cell(v) for v in row) + " |" for row in rows]
    return "\n".join(lines)


def write_report(out: str | Path, name: str, result: dict, table: str | None = None, title: str = "") -> Path:
    """Write ``out/name.json`` (``result``) and, with a ``table``, ``out/name.md`` (``# title`` and the table);
    returns the JSON path."""
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    path = out / f"{name}.json"
    path.write_text(json.dumps(result, indent=2))
    if table is not None:
        (out / f"{name}.md").write_text(f"# {title or name}\n\n{table}\n")
    return path
