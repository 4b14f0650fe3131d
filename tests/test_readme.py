"""The README's quickstart runs as written from a plain clone (nothing beside the repository), as the notebook
``examples/quickstart.ipynb`` that holds it cell by cell; its commands parse; the docs' tree is the package's.
(``docs/usage.md``'s snippets: ``tests/test_docs.py``.)"""

import re
import shlex
from pathlib import Path

import nbformat
import pytest
from nbclient import NotebookClient

from .conftest import REPO

NOTEBOOK = REPO / "examples" / "quickstart.ipynb"


def snippets(path: Path) -> list[str]:
    return re.findall(r"```python\n(.*?)```", path.read_text(), re.S)


def test_the_notebook_is_the_readme_quickstart_cell_by_cell():
    """``examples/quickstart.ipynb`` holds the README's quickstart as it is (its code cells, joined, begin with
    the README's snippet), so that running the notebook runs the README."""
    (quickstart,) = snippets(REPO / "README.md")
    cells = [c.source for c in nbformat.read(NOTEBOOK, as_version=4).cells if c.cell_type == "code"]
    assert "\n\n".join(cells).startswith(quickstart.strip("\n"))


def test_the_readme_quickstart_runs_from_a_plain_clone(tmp_path):
    """The notebook (the README's quickstart, then the plot and the graph report shown) in a folder with nothing
    beside it (no ../shared): a dataset, a layer, the graph metrics, a training, an evaluation, the plots."""
    work = tmp_path / "clone"
    work.mkdir()
    notebook = nbformat.read(NOTEBOOK, as_version=4)
    NotebookClient(notebook, timeout=600, kernel_name="python3", resources={"metadata": {"path": str(work)}}).execute()
    outputs = [o for c in notebook.cells if c.cell_type == "code" for o in c.outputs]
    text = "".join(o.get("text", "") for o in outputs)
    assert "rmse" in text and "sigma" in text and "torch.Size([" in text
    assert sum("image/png" in o.get("data", {}) for o in outputs) == 2  # the prediction plot and the graph report
    assert (work / "quickstart" / "prediction.png").stat().st_size > 10_000
    assert (work / "quickstart" / "run" / "checkpoints" / "best.ckpt").is_file()
    assert not (tmp_path / "shared").exists()


def test_the_architecture_tree_matches_the_package():
    """Every part of the package is named in the tree of docs/architecture.md, and every ``swift_pyg/<path>`` the
    docs name exists."""
    package = REPO / "swift_pyg"
    parts = {p.name for p in package.iterdir() if p.is_dir() and (p / "__init__.py").is_file()}
    parts |= {p.name for p in package.glob("*.py") if p.name != "__init__.py"}
    text = (REPO / "docs" / "architecture.md").read_text()
    tree = re.search(r"```\n(swift_pyg/.*?)```", text, re.S).group(1)
    assert not sorted(p for p in parts if not re.search(rf"(^|\s){re.escape(p)}(/|\s)", tree, re.M))
    for doc in [REPO / "README.md", *(REPO / "docs").glob("*.md")]:
        for name in re.findall(r"`swift_pyg/([\w./]+)`", doc.read_text()):
            assert (package / name).exists(), (doc.name, name)


def readme_commands() -> list[str]:
    """The concrete ``swift-pyg`` commands the README shows: the lines of its bash blocks and the inline ones with
    options (the command table's placeholders left out)."""
    text = (REPO / "README.md").read_text()
    blocks = "\n".join(re.findall(r"```bash\n(.*?)```", text, re.S))
    lines = [line.split("#")[0].strip() for line in blocks.splitlines() if line.startswith("swift-pyg ")]
    inline = [c for c in re.findall(r"`(swift-pyg [a-z]+ --[^`]*)`", text) if "NAME" not in c and "DIR" not in c]
    return lines + inline


def test_the_readme_commands_parse_and_their_configurations_resolve(tmp_path):
    """Every command the README shows is one the command line takes, and where it names configurations, they
    resolve (its ``data.raw`` pointed at an existing folder); the error it quotes is the one the package prints."""
    from swift_pyg.cli import build_parser, main
    from swift_pyg.config import load_config

    commands = readme_commands()
    assert len(commands) >= 6, commands
    parser = build_parser()
    for command in commands:
        args, extra = parser.parse_known_args(shlex.split(command)[1:])
        assert all("=" in token and not token.startswith("-") for token in extra), command
        if getattr(args, "config", None):
            overrides = [f"data.raw={tmp_path}" if o.startswith("data.raw=") else o for o in [*args.overrides, *extra]]
            load_config(args.config, overrides)
    with pytest.raises(SystemExit, match="swift-pyg: error: config key 'data.batch_size': 'abc' is not a whole number"):
        main(["train", "--config", "sim", "--out", str(tmp_path / "run"), "data.batch_size=abc"])
