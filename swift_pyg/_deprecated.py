"""Deprecated aliases of renamed or moved public names, kept for one release."""

from __future__ import annotations

import warnings
from importlib import import_module


def moved(module: str, names: dict[str, str]):
    """A module ``__getattr__`` that serves each old name of ``names`` (``old -> "package.module:new"``) with
    a ``DeprecationWarning`` naming the new place."""

    def __getattr__(name: str):
        if name not in names:
            raise AttributeError(f"module {module!r} has no attribute {name!r}")
        target, attribute = names[name].split(":")
        warnings.warn(
            f"{module}.{name} moved to {target}.{attribute}; the old name goes in the next release",
            DeprecationWarning,
            stacklevel=2,
        )
        return getattr(import_module(target), attribute)

    return __getattr__
