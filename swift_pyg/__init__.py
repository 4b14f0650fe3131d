"""SWIFT trajectory prediction as a PyTorch Geometric library (see ``docs/`` and the README)."""

from importlib.metadata import PackageNotFoundError, version

try:
    __version__ = version("swift_pyg")  # one owner: setup.cfg
except PackageNotFoundError:  # a source tree that was never installed
    __version__ = "unknown"
