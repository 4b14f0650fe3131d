"""The Flow Regime Encoder: scene statistics -> regime-weighted features -> (alpha, beta, gamma)."""

from __future__ import annotations

import torch
from torch import Tensor, nn
from torch_geometric.nn import MLP

from ..flow.statistics import STAT_NAMES

#: Typical magnitude of each statistic of :data:`~swift_pyg.flow.statistics.STAT_NAMES` (m/s, m/s,
#: veh/km, m, s, m/s², agents, lanes): inputs are divided by these so that all are of order one.
FEATURE_SCALES = (30.0, 5.0, 100.0, 100.0, 5.0, 2.0, 20.0, 5.0)


class FlowRegimeEncoder(nn.Module):
    r"""Flow Regime Encoder of the paper (eq. fre-encoders):

    .. math::
        (h_r, w_r) = \phi_r(\mathcal{F}_s), \quad r \in \{f, s, c\}, \qquad
        h = \sum_r \operatorname{softmax}(w)_r\, h_r, \qquad
        (\alpha, \beta, \gamma) = \sigma(\mathrm{MLP}(h)) \in (0, 1)^3 .

    The confidences :math:`w_r` double as regime logits for the regime loss :math:`L_b`
    (:func:`swift_pyg.losses.regime_loss`).

    Args:
        in_features: number of scene statistics (default: those of :func:`~swift_pyg.flow.scene_statistics`).
        hidden: width of the regime encoders and of h.
        feature_scales: divisors of the inputs (default :data:`FEATURE_SCALES`).
        with_params: build the decoder of (alpha, beta, gamma); without it (a model that does not use them)
            ``params`` is None and only the regime logits are produced.

    Shapes:
        - input: ``[B, in_features]`` scene statistics
        - output: ``params [B, 3]`` (alpha, beta, gamma), ``logits [B, 3]``, ``weights [B, 3]`` (softmax)
    """

    def __init__(
        self,
        in_features: int = len(STAT_NAMES),
        hidden: int = 64,
        feature_scales=FEATURE_SCALES,
        with_params: bool = True,
    ):
        super().__init__()
        scales = torch.as_tensor(feature_scales, dtype=torch.float)
        if scales.numel() != in_features:
            raise ValueError(f"feature_scales has {scales.numel()} entries for {in_features} features")
        self.register_buffer("feature_scales", scales)
        # Each encoder's last output is its confidence w_r; without the decoder h_r is not needed (nor built).
        out = hidden + 1 if with_params else 1
        self.regime_encoders = nn.ModuleList(MLP([in_features, hidden, out], norm=None) for _ in range(3))
        self.decoder = MLP([hidden, hidden, 3], norm=None) if with_params else None
        self.reset_parameters()

    def reset_parameters(self):
        for mlp in (*self.regime_encoders, *([self.decoder] if self.decoder is not None else [])):
            mlp.reset_parameters()

    def forward(self, stats: Tensor) -> tuple[Tensor | None, Tensor, Tensor]:
        z = stats / self.feature_scales
        out = torch.stack([encoder(z) for encoder in self.regime_encoders], 1)  # [B, 3, hidden + 1] (or [B, 3, 1])
        h, logits = out[..., :-1], out[..., -1]
        weights = logits.softmax(-1)
        if self.decoder is None:
            return None, logits, weights
        params = torch.sigmoid(self.decoder((weights.unsqueeze(-1) * h).sum(1)))
        return params, logits, weights
