"""Models assembled from :mod:`swift_pyg.nn`, and baselines."""

from .baselines import ConstantVelocity, LSTMBaseline
from .prediction import Prediction, modes
from .swift import SWIFT, SWIFTConfig, SWIFTOutput

__all__ = ["SWIFT", "ConstantVelocity", "LSTMBaseline", "Prediction", "SWIFTConfig", "SWIFTOutput", "modes"]
