"""Tests that can fail: each test strengthened by the convergence issue run against the defect it guards.

    python benchmarks/test_strength.py [--out DIR]

For every entry of :data:`MUTATIONS` the source line is replaced by its defect, the test is run (its own pytest
process), and the source restored, whatever happens. A test that still passes on its defect guards nothing.
Prints a table and writes test_strength.json; exits with 1 where a test passes on its defect.
"""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

from _common import REPO, parser, table, write

#: defect: (source file, line as it is, the line with the defect, the test that must fail on it).
MUTATIONS = {
    "the static encoder reads scene 0's keys for every agent": (
        "swift_pyg/nn/trajectory_stages.py",
        "return self.mamba(self.attention(query, keys, key_mask, batch), mask)",
        "return self.mamba(self.attention(query, keys, key_mask, batch * 0), mask)",
        "tests/nn/test_trajectory_stages.py::test_the_static_encoder_reads_its_scenes_valid_keys_and_its_observed_steps",
    ),
    "the static encoder's BiMamba ignores the history mask": (
        "swift_pyg/nn/trajectory_stages.py",
        "return self.mamba(self.attention(query, keys, key_mask, batch), mask)",
        "return self.mamba(self.attention(query, keys, key_mask, batch), None)",
        "tests/nn/test_trajectory_stages.py::test_the_static_encoder_reads_its_scenes_valid_keys_and_its_observed_steps",
    ),
    "the dynamic encoder without its self-attention among the modes": (
        "swift_pyg/nn/trajectory_stages.py",
        "return self.self_attention(self.cross(query, keys, key_mask, batch))",
        "return self.cross(query, keys, key_mask, batch)",
        "tests/nn/test_trajectory_stages.py::test_the_dynamic_encoder_reads_its_scenes_keys_and_mixes_the_modes",
    ),
    "the hybrid decoder reads missing static steps": (
        "swift_pyg/nn/trajectory_stages.py",
        "return self.mamba(joint, torch.cat((modes, mask, modes), 1), first=self.modes)",
        "return self.mamba(joint, torch.cat((modes, torch.ones_like(mask), modes), 1), first=self.modes)",
        "tests/nn/test_trajectory_stages.py::test_the_hybrid_decoder_reads_the_observed_static_queries_and_every_mode",
    ),
    "the scene statistics never reach the regime encoders (zero gradients)": (
        "swift_pyg/nn/flow_regime.py",
        "z = stats / self.feature_scales",
        "z = stats / self.feature_scales * 0",
        "tests/nn/test_flow_regime.py::test_gradients_reach_every_parameter",
    ),
    "an OVM fit returned although its sensitivity sits at a bound": (
        "swift_pyg/flow/ovm.py",
        "        if a in a_bounds:",
        "        if False:",
        "tests/flow/test_ovm.py::test_fit_holds_the_sensitivity_within_its_bounds",
    ),
}


def fails_on(path: Path, line: str, defect: str, test: str) -> bool:
    """Whether ``test`` fails with ``line`` of ``path`` replaced by ``defect`` (the file restored after)."""
    text = path.read_text()
    if text.count(line) != 1:
        raise SystemExit(f"{path}: the line {line!r} is not there exactly once; update MUTATIONS")
    path.write_text(text.replace(line, defect))
    try:
        run = subprocess.run([sys.executable, "-m", "pytest", "-q", "-x", "-p", "no:cacheprovider", test],
                             cwd=REPO, capture_output=True, text=True)  # fmt: skip
    finally:
        path.write_text(text)
    return run.returncode != 0


def main():
    args = parser(__doc__).parse_args()
    rows, result = [], {}
    for defect, (source, line, mutated, test) in MUTATIONS.items():
        failed = fails_on(REPO / source, line, mutated, test)
        result[defect] = {"source": source, "test": test, "fails_on_defect": failed}
        rows.append({"defect": defect, "test": test.split("::")[-1], "fails on it": "yes" if failed else "NO"})
    print(table(rows, list(rows[0])))
    write(__file__, args.out, result)
    if not all(r["fails_on_defect"] for r in result.values()):
        sys.exit(1)


if __name__ == "__main__":
    main()
