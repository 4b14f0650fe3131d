"""Models assembled from :mod:`swift_pyg.nn`, and baselines."""

from .baselines import ConstantVelocity, LSTMBaseline, MLPBaseline
from .prediction import Prediction
from .swift import PAPER_VARIANTS, SWIFT, SWIFTAblations, SWIFTArchitecture, SWIFTConfig, SWIFTLoss

__all__ = [
    "PAPER_VARIANTS",
    "SWIFT",
    "ConstantVelocity",
    "LSTMBaseline",
    "MLPBaseline",
    "Prediction",
    "SWIFTAblations",
    "SWIFTArchitecture",
    "SWIFTConfig",
    "SWIFTLoss",
]
