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
