"""Models assembled from :mod:`swift_pyg.nn`, and baselines."""
from .baselines import ConstantVelocity

__all__ = ["ConstantVelocity"]
