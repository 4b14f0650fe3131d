"""The package's imports run one way (docs/architecture.md): ground floor, then data / sim / flow / smallworld /
losses, then nn, then models, then config / checkpoint / viz, then train, then the run ledger, then experiments /
workflows, then the command line; nn stands on no smallworld module, and no modules import each other in a circle
(lazy imports inside functions count)."""

import ast
from pathlib import Path

import pytest

PACKAGE = Path(__file__).resolve().parents[1] / "swift_pyg"
LAYERS = {
    **dict.fromkeys(("kernels", "batching", "checks", "dense", "edges", "metrics", "protocol", "report_io"), 0),
    **dict.fromkeys(("data", "sim", "flow", "smallworld", "losses"), 1),
    "nn": 2,
    "models": 3,
    **dict.fromkeys(("config", "checkpoint", "viz"), 4),
    "train": 5,
    "runs": 6,
    **dict.fromkeys(("experiments", "workflows"), 7),
    **dict.fromkeys(("cli", "__main__"), 8),
}
#: Imports forbidden although the layers would allow them: what nn and smallworld share lives on the ground.
FORBIDDEN = {("nn", "smallworld")}


def component(module: str) -> str:
    """The top-level part of the package a dotted module name belongs to (``swift_pyg.nn.conv.x`` -> ``nn``)."""
    return module.split(".")[1]


def imported_modules(path: Path) -> list[tuple[int, str]]:
    """Every swift_pyg module that ``path`` imports (also inside functions), with its line."""
    parts = ("swift_pyg", *path.relative_to(PACKAGE).with_suffix("").parts)
    package = parts[:-1]  # the package a relative import starts from (for __init__.py: its own)
    found = []
    for node in ast.walk(ast.parse(path.read_text(), str(path))):
        if isinstance(node, ast.Import):
            found += [(node.lineno, a.name) for a in node.names if a.name.startswith("swift_pyg.")]
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = package[: len(package) - node.level + 1]
                module = ".".join((*base, node.module) if node.module else base)
            else:
                module = node.module or ""
            if module == "swift_pyg":  # from swift_pyg import nn / from .. import kernels (not __version__)
                found += [(node.lineno, f"swift_pyg.{a.name}") for a in node.names if not a.name.startswith("__")]
            elif module.startswith("swift_pyg."):
                found.append((node.lineno, module))
    return found


def violations(path: Path) -> list[str]:
    own = component(".".join(("swift_pyg", *path.relative_to(PACKAGE).with_suffix("").parts)))
    out = []
    for line, module in imported_modules(path):
        other = component(module)
        if other == own:
            continue
        if other not in LAYERS or own not in LAYERS:
            out.append(f"{path.name}:{line}: {own} -> {other}: a part of the package missing from LAYERS")
        elif LAYERS[other] > LAYERS[own] or (own, other) in FORBIDDEN:
            out.append(f"{path.relative_to(PACKAGE)}:{line}: {own} (layer {LAYERS[own]}) imports {module}")
    return out


def test_no_lower_layer_imports_a_higher_one():
    problems = [v for path in sorted(PACKAGE.rglob("*.py")) for v in violations(path)]
    assert not problems, "\n".join(problems)


@pytest.mark.parametrize(
    "source, message",
    [
        ("from ..smallworld.anneal import edge_slots\n", "nn (layer 2) imports swift_pyg.smallworld.anneal"),
        ("from ..train import fit\n", "nn (layer 2) imports swift_pyg.train"),
        ("import swift_pyg.models\n", "nn (layer 2) imports swift_pyg.models"),
    ],
)
def test_the_check_catches_an_upward_or_forbidden_import(tmp_path, monkeypatch, source, message):
    fake = tmp_path / "swift_pyg"
    (fake / "nn").mkdir(parents=True)
    (fake / "nn" / "layer.py").write_text(source)
    monkeypatch.setattr(__import__(__name__, fromlist=["PACKAGE"]), "PACKAGE", fake)
    assert any(message in v for v in violations(fake / "nn" / "layer.py"))


def test_sources_hold_no_tab_characters():
    root = PACKAGE.parent
    tabs = [
        str(p.relative_to(root))
        for folder in ("swift_pyg", "tests", "benchmarks", "examples")
        for p in (root / folder).rglob("*.py")
        if "\t" in p.read_text()
    ]
    assert not tabs, tabs


def module_name(path: Path) -> str:
    parts = ("swift_pyg", *path.relative_to(PACKAGE).with_suffix("").parts)
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


def import_graph():
    """Module -> each swift_pyg module it imports, as files: a package's import is its ``__init__``'s."""
    import networkx as nx

    modules = {module_name(path): path for path in PACKAGE.rglob("*.py")}
    graph = nx.DiGraph()
    for name, path in modules.items():
        graph.add_node(name)
        for _, module in imported_modules(path):
            while module not in modules:  # from swift_pyg.x import name: the module x
                module = module.rpartition(".")[0]
            own_package = name.startswith(module + ".")  # a submodule reading its package's __init__
            if module != name and not own_package:
                graph.add_edge(name, module)
    return graph


def test_no_modules_import_each_other_in_a_circle():
    import networkx as nx

    circles = [sorted(c) for c in nx.strongly_connected_components(import_graph()) if len(c) > 1]
    assert not circles, circles


def test_the_circle_check_finds_a_lazy_import_circle(tmp_path, monkeypatch):
    fake = tmp_path / "swift_pyg"
    (fake / "experiments").mkdir(parents=True)
    (fake / "__init__.py").write_text("")
    (fake / "experiments" / "__init__.py").write_text("")
    (fake / "experiments" / "runner.py").write_text("def run():\n    from .flowadapt import grid\n")
    (fake / "experiments" / "flowadapt.py").write_text("from .runner import run\n")
    monkeypatch.setattr(__import__(__name__, fromlist=["PACKAGE"]), "PACKAGE", fake)
    import networkx as nx

    circles = [c for c in nx.strongly_connected_components(import_graph()) if len(c) > 1]
    assert circles == [{"swift_pyg.experiments.runner", "swift_pyg.experiments.flowadapt"}]
