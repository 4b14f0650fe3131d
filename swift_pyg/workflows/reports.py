"""``swift-pyg report``: a dataset in, the tables of :mod:`swift_pyg.smallworld.report` and
:mod:`swift_pyg.flow.report` written by :func:`swift_pyg.report_io.write_report` and drawn by
:mod:`swift_pyg.viz` (JSON, Markdown, PNG)."""

from __future__ import annotations

from pathlib import Path

from ..config import dataset_from_config, graph_spec, regime_ovm
from ..edges import RADIUS_M
from ..flow.ovm import OptimalVelocityModel
from ..flow.report import PUBLISHED_SHARES, regime_report
from ..report_io import write_report
from ..smallworld.report import graph_report
from ..smallworld.spec import SmallWorldSpec
from ..viz import plot_graph_metrics, plot_regimes

#: The reports of ``swift-pyg report``.
REPORTS = ("graphs", "regimes")


def write_graph_report(
    dataset, out: str | Path, spec: SmallWorldSpec = SmallWorldSpec(), title: str = "", echo: bool = True, **options
) -> dict:
    """``graph_report.json`` / ``.md`` / ``.png`` of :func:`~swift_pyg.smallworld.report.graph_report` (its
    ``options``: max_scenes, batch_size, radius, k, seed, progress) in ``out``; ``echo`` prints the table."""
    report = graph_report(dataset, spec, title, **options)
    if echo:
        print(report.table)
    write_report(out, "graph_report", report.result, report.table, f"Graph report: {title}" if title else "")
    plot_graph_metrics(report.metrics, Path(out) / "graph_report.png", title)
    return report.result


def write_regime_report(
    dataset,
    out: str | Path,
    title: str = "",
    model: OptimalVelocityModel = OptimalVelocityModel(),
    progress: bool = True,
    published: tuple | None = None,
) -> dict:
    """``regime_report.json`` / ``.md`` / ``.png`` of :func:`~swift_pyg.flow.report.regime_report` in ``out``
    (``model``: the regime OVM that labels the regimes, printed with its unstable band)."""
    report = regime_report(dataset, title, model, progress=progress, published=published)
    band = report.result["unstable_spacing_m"]
    print(f"regime OVM: {model}")
    print(f"unstable (synchronized) for spacings {band[0]:.1f}-{band[1]:.1f} m (V'(s) >= a/2, a = {model.a:g})")
    print(report.table)
    write_report(out, "regime_report", report.result, report.table, f"Regime report: {title}" if title else "")
    plot_regimes(report.stats.numpy(), report.regimes.numpy(), Path(out) / "regime_report.png", title)
    return report.result


def report(
    kind: str, config: dict, out: str | Path, split: str = "test", max_scenes: int | None = None,
    radius: float = RADIUS_M, k: int = 3,
) -> dict:  # fmt: skip
    """The ``graphs`` or ``regimes`` report (:data:`REPORTS`) of the ``split`` of ``config``'s dataset, under
    its graph spec or regime OVM, with the paper's published regime shares where it gives them; the graph
    report compares E_op with a radius graph of ``radius`` m and a ``k``-NN graph over ``max_scenes``."""
    if kind not in REPORTS:
        raise ValueError(f"unknown report {kind!r}; one of {REPORTS}")
    dataset = dataset_from_config(config, split)
    source = config["data"]["source"]
    title = f"{source} {split}"
    if kind == "regimes":
        result = write_regime_report(dataset, out, title, regime_ovm(config), published=PUBLISHED_SHARES.get(source))
        print(f"wrote {Path(out) / 'regime_report.json'}, .md and .png")
        return result
    result = write_graph_report(dataset, out, graph_spec(config), title, max_scenes=max_scenes, radius=radius, k=k,
                                seed=config["seed"])  # fmt: skip
    print(f"wrote {Path(out) / 'graph_report.json'}, .md and .png")
    return result
