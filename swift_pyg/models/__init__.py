"""Models assembled from :mod:`swift_pyg.nn`, and baselines."""

from .baselines import ConstantVelocity, LSTMBaseline, MLPBaseline
from .prediction import Prediction, modes
from .swift import PAPER_VARIANTS, SWIFT, SWIFTConfig, SWIFTOutput

__all__ = [
    "PAPER_VARIANTS",
    "SWIFT",
    "ConstantVelocity",
    "LSTMBaseline",
    "MLPBaseline",
    "Prediction",
    "SWIFTConfig",
    "SWIFTOutput",
    "modes",
]
