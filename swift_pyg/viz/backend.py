"""The one matplotlib set-up of the package: figures made without pyplot, so that writing a plot never switches
the backend of the caller (a notebook's inline or widget backend stays as it is) and no figure is left open."""

from __future__ import annotations


def subplots(nrows: int = 1, ncols: int = 1, *, figsize: tuple[float, float] | None = None, **kwargs):
    """``(figure, axes)`` as ``matplotlib.pyplot.subplots`` returns them, on a :class:`matplotlib.figure.Figure`
    of its own (``figure.savefig`` writes it; shown in a notebook as any figure)."""
    from matplotlib.figure import Figure

    figure = Figure(figsize=figsize)
    return figure, figure.subplots(nrows, ncols, **kwargs)
