"""The README's Python snippets run as written, top to bottom in one session, against ../shared/data."""

import re
import subprocess
import sys

from .conftest import REPO, SHARED_DATA, require


def snippets() -> list[str]:
    return re.findall(r"```python\n(.*?)```", (REPO / "README.md").read_text(), re.S)


def test_the_readme_has_snippets_for_every_part():
    text = "\n".join(snippets())
    for name in ("NGSIM(", "CoInfluencedConv(", "StaticEncoder(", "SWIFT(", "SmallWorldSpec(", "FlowRegimeEncoder("):
        assert name in text, name


def test_the_readme_snippets_run_as_written(tmp_path):
    require(SHARED_DATA)
    (tmp_path / "shared").symlink_to(SHARED_DATA.parent)  # ../shared/data as beside a checkout
    work = tmp_path / "work"
    work.mkdir()
    script = work / "readme.py"
    script.write_text("\n\n".join(snippets()))
    result = subprocess.run([sys.executable, str(script)], cwd=work, capture_output=True, text=True, timeout=600)
    assert result.returncode == 0, result.stderr[-3000:]
    assert "rmse" in result.stdout and "sigma" in result.stdout


def layout_section(path, heading: str) -> str:
    text = path.read_text()
    start = text.index(heading)
    end = text.find("\n## ", start + len(heading))
    return text[start : end if end > 0 else None]


def test_the_layout_sections_match_the_tree():
    """Every part of the package is named in the README's Layout section (``swift_pyg/<part>``) and in the tree of
    docs/architecture.md, and every path they name exists."""
    package = REPO / "swift_pyg"
    parts = {p.name for p in package.iterdir() if p.is_dir() and (p / "__init__.py").is_file()}
    parts |= {p.name for p in package.glob("*.py") if p.name != "__init__.py"}
    readme = layout_section(REPO / "README.md", "## Layout")
    assert not sorted(p for p in parts if f"swift_pyg/{p}" not in readme)
    tree = re.search(r"```\n(swift_pyg/.*?)```", (REPO / "docs" / "architecture.md").read_text(), re.S).group(1)
    assert not sorted(p for p in parts if not re.search(rf"(^|\s){re.escape(p)}(/|\s)", tree, re.M))
    for name in re.findall(r"`swift_pyg/([\w./]+)`", readme):
        assert (package / name).exists(), name
