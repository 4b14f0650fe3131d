"""Training losses of SWIFT (paper, Training Details), all masked."""
from __future__ import annotations

import torch.nn.functional as F
from torch import Tensor


def regime_loss(logits: Tensor, regime: Tensor, ignore_index: int = -1) -> Tensor:
    """L_b: cross-entropy between the Flow Regime Encoder's logits ``[B, 3]`` and the regime labels
    ``[B]`` (0 free, 1 synchronized, 2 congested); scenes labelled ``ignore_index`` are left out."""
    return F.cross_entropy(logits, regime, ignore_index=ignore_index)
