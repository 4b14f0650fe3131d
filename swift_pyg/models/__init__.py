"""Models assembled from :mod:`swift_pyg.nn`, and baselines."""

from .baselines import ConstantVelocity, LSTMBaseline, MLPBaseline
from .prediction import Prediction
from .swift import PAPER_VARIANTS, SWIFT, SWIFTConfig

__all__ = [
    "PAPER_VARIANTS",
    "SWIFT",
    "ConstantVelocity",
    "LSTMBaseline",
    "MLPBaseline",
    "Prediction",
    "SWIFTConfig",
]
