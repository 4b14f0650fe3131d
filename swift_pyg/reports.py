"""The report workflows: a dataset in, the tables of :mod:`swift_pyg.smallworld.report` and
:mod:`swift_pyg.flow.report` written by :func:`swift_pyg.report_io.write_report` and drawn by
:mod:`swift_pyg.viz` (JSON, Markdown, PNG)."""

from __future__ import annotations

from pathlib import Path

from .flow.ovm import OptimalVelocityModel
from .flow.report import regime_report
from .report_io import write_report
from .smallworld.report import graph_report
from .smallworld.spec import SmallWorldSpec
from .viz import plot_graph_metrics, plot_regimes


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
    (``model``: the calibration that labels the regimes, printed with its unstable band)."""
    report = regime_report(dataset, title, model, progress=progress, published=published)
    band = report.result["unstable_spacing_m"]
    print(f"calibration: {model}")
    print(f"unstable (synchronized) for spacings {band[0]:.1f}-{band[1]:.1f} m (V'(s) >= a/2, a = {model.a:g})")
    print(report.table)
    write_report(out, "regime_report", report.result, report.table, f"Regime report: {title}" if title else "")
    plot_regimes(report.stats.numpy(), report.regimes.numpy(), Path(out) / "regime_report.png", title)
    return report.result
