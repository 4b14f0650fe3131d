"""The Python snippets of ``docs/usage.md`` run as written, top to bottom in one session, against the real
recordings in ../shared/data (skipped without)."""

from pathlib import Path

from .conftest import REPO, SHARED_DATA, require
from .scripts import run_as_main
from .test_readme import snippets


def run_snippets(path: Path, work: Path) -> str:
    """Run the Python snippets of ``path`` top to bottom as one script in the folder ``work``; its output."""
    work.mkdir(parents=True, exist_ok=True)
    script = work / "snippets.py"
    script.write_text("\n\n".join(snippets(path)))
    return run_as_main(script, cwd=work)


def test_the_usage_guide_has_snippets_for_every_part():
    text = "\n".join(snippets(REPO / "docs" / "usage.md"))
    for name in ("NGSIM(", "CoInfluencedConv(", "StaticEncoder(", "SWIFT(", "SmallWorldSpec(", "FlowRegimeEncoder("):
        assert name in text, name


def test_the_usage_guide_snippets_run_as_written(tmp_path):
    require(SHARED_DATA)
    (tmp_path / "shared").symlink_to(SHARED_DATA.parent)  # ../shared/data as beside a checkout
    out = run_snippets(REPO / "docs" / "usage.md", tmp_path / "work")
    assert "rmse" in out and "sigma" in out
