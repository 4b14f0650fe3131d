r"""The information-acquisition cost of the paper's equation (costfunction).

For agent :math:`i` with connected set :math:`\mathcal{N}(i)`:

.. math::
    \mathcal{J}(v_i) = \alpha \sum_{j \in \mathcal{N}(i)} \phi(i, j)^{\varphi}
        + \beta \sum_{w \notin \mathcal{N}(i) \cup \{i\}} \; \min_{j \in \mathcal{N}(i) \cup \{i\}} \phi(w, j).

Where the agent itself counts: the paper's edge rule sets :math:`e_{ii} = 1`, so agent :math:`i` belongs to
its own information set. It is a source in the minimum (it observes every other agent directly, at its
own distance) and it is not a term of the isolation sum. Hence :math:`\mathcal{N}(i) = \emptyset` is
well defined: :math:`\mathcal{J} = \beta \sum_{w \ne i} \phi(w, i)`; connecting :math:`j` pays
:math:`\alpha\,\phi(i, j)^\varphi` and saves isolation for the agents closer to :math:`j` than to the rest.
Distances must be dimensionless (see :mod:`.distance`); padded agents (``valid`` false) take no part.
"""

from __future__ import annotations

import torch
from torch import Tensor


def _as_scene(value, like: Tensor) -> Tensor:
    """A scalar or per-scene ``[B]`` weight, shaped to broadcast against ``[B, N]``."""
    value = torch.as_tensor(value, dtype=like.dtype, device=like.device)
    return value.reshape(-1, 1) if value.ndim else value


def information_cost(
    dist: Tensor, connected: Tensor, alpha, beta, varphi: float, valid: Tensor | None = None
) -> Tensor:
    """:math:`\\mathcal{J}(v_i)` of every agent of every scene at once.

    Args:
        dist: ``[B, N, N]`` dimensionless distances.
        connected: ``[B, N, N]`` bool, ``connected[b, i, j]``: agent j is in N(i) (the diagonal is ignored).
        alpha, beta: connection and isolation weights, scalars or per scene ``[B]``.
        varphi: the connection-cost exponent.
        valid: ``[B, N]`` real agents (default: all).

    Returns:
        ``[B, N]`` costs (0 for padded agents).
    """
    b, n, _ = dist.shape
    valid = torch.ones(b, n, dtype=torch.bool, device=dist.device) if valid is None else valid
    eye = torch.eye(n, dtype=torch.bool, device=dist.device)
    members = connected & ~eye & valid[:, None, :] & valid[:, :, None]
    connection = (dist.pow(varphi) * members).sum(-1)
    sources = members | eye  # N(i) plus i itself
    # nearest[b, i, w] = min over j in sources(i) of dist[b, w, j]
    nearest = dist[:, None, :, :].masked_fill(~sources[:, :, None, :], float("inf")).amin(-1)
    isolated = valid[:, None, :] & ~sources & valid[:, :, None]
    isolation = (nearest.masked_fill(~isolated, 0.0)).sum(-1)
    return (_as_scene(alpha, dist) * connection + _as_scene(beta, dist) * isolation) * valid
