"""benchmarks/test_strength.py: every defect it plants names a source line that is there, and a test that exists."""

import runpy

from .scripts import REPO


def test_every_mutation_names_a_line_and_a_test_that_exist(monkeypatch):
    monkeypatch.syspath_prepend(str(REPO / "benchmarks"))
    mutations = runpy.run_path(str(REPO / "benchmarks" / "test_strength.py"), run_name="strength")["MUTATIONS"]
    for defect, (source, line, mutated, test) in mutations.items():
        assert (REPO / source).read_text().count(line) == 1 and mutated != line, defect
        path, name = test.split("::")
        assert f"def {name}(" in (REPO / path).read_text(), defect
