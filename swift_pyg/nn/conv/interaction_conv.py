"""The three directed-interaction graph convolutions of SWIFT (paper, Interaction Reasoning)."""
from __future__ import annotations

import torch
from torch import Tensor
from torch.nn import Parameter
from torch_geometric.nn.conv import MessagePassing
from torch_geometric.nn.dense.linear import Linear
from torch_geometric.nn.inits import zeros
from torch_geometric.typing import Adj, OptTensor

from .adjacency import co_influenced_adjacency, co_influencing_adjacency, direct_adjacency, normalize


class _InteractionConv(MessagePassing):
    """Shared machinery: build the layer's adjacency M from the interaction edges, normalise it to
    D^-1/2 M D^-1/2 (cached like ``GCNConv(cached=True)``), then propagate ``x W``."""

    adjacency = None  # set by subclasses: (edge_index, edge_weight, num_nodes) -> (index, weight)

    def __init__(self, in_channels: int, out_channels: int, cached: bool = False, bias: bool = True, **kwargs):
        kwargs.setdefault("aggr", "add")
        super().__init__(**kwargs)
        self.in_channels, self.out_channels, self.cached = in_channels, out_channels, cached
        self.lin = Linear(in_channels, out_channels, bias=False, weight_initializer="glorot")
        self.bias = Parameter(torch.empty(out_channels)) if bias else None
        self._cached = None
        self.reset_parameters()

    def reset_parameters(self):
        super().reset_parameters()
        self.lin.reset_parameters()
        if self.bias is not None:
            zeros(self.bias)
        self._cached = None

    def normalized_adjacency(self, edge_index: Tensor, edge_weight: OptTensor, num_nodes: int):
        """``(index, weight)`` of D^-1/2 M D^-1/2 (index[0] = source j, index[1] = receiver i)."""
        if self.cached and self._cached is not None:
            return self._cached
        index, weight = type(self).adjacency(edge_index, edge_weight, num_nodes)
        result = (index, normalize(index, weight, num_nodes))
        if self.cached:
            self._cached = result
        return result

    def forward(self, x: Tensor, edge_index: Adj, edge_weight: OptTensor = None) -> Tensor:
        index, weight = self.normalized_adjacency(edge_index, edge_weight, x.size(0))
        return self.forward_normalized(x, index, weight)

    def forward_normalized(self, x: Tensor, index: Tensor, weight: Tensor) -> Tensor:
        """The layer on a precomputed :meth:`normalized_adjacency` (to share it between layers)."""
        out = self.propagate(index, x=self.lin(x), edge_weight=weight)
        return out if self.bias is None else out + self.bias

    def message(self, x_j: Tensor, edge_weight: Tensor) -> Tensor:
        return edge_weight.view(-1, 1) * x_j

    def __repr__(self) -> str:
        return f"{type(self).__name__}({self.in_channels}, {self.out_channels})"


class DirectInteractionConv(_InteractionConv):
    r"""Direct-interaction convolution (the paper's :math:`H_p`):

    .. math::
        \mathbf{H}_p = \mathbf{D}_p^{-1/2} \mathbf{M}_p \mathbf{D}_p^{-1/2} \mathbf{X} \mathbf{W}_p,
        \qquad M_p(i, j) = e_{ij} \lor e_{ji},

    with :math:`\mathbf{D}_p = \operatorname{diag}(\sum_j M_p(i, j))`. For soft edges the "or" is
    :math:`1 - (1 - e_{ij})(1 - e_{ji})`. This is the symmetrised first-order proximity of Tong et al.'s
    DGCN (2020); unlike ``GCNConv`` no self-loops are added: an edge ``i -> i`` in ``edge_index`` (the
    paper's :math:`e_{ii} = 1`) is kept as given.

    Args:
        in_channels: size of each input feature.
        out_channels: size of each output feature.
        cached: cache the normalised adjacency of the first call (transductive use, as ``GCNConv``).
        bias: add a learnable bias.
        **kwargs: of :class:`torch_geometric.nn.conv.MessagePassing`.

    Shapes:
        - **input:** node features :math:`(|\mathcal{V}|, F_{in})`, edge indices :math:`(2, |\mathcal{E}|)`
          (row 0: influencing agent j, row 1: influenced agent i), edge weights :math:`(|\mathcal{E}|)` in [0, 1]
          *(optional)*
        - **output:** node features :math:`(|\mathcal{V}|, F_{out})`
    """

    adjacency = staticmethod(direct_adjacency)


class CoInfluencedConv(_InteractionConv):
    r"""Co-influenced convolution (the paper's :math:`H_i`): agents influenced by the same agent exchange
    messages.

    .. math::
        \mathbf{H}_i = \mathbf{D}_i^{-1/2} \mathbf{M}_i \mathbf{D}_i^{-1/2} \mathbf{X} \mathbf{W}_i,
        \qquad M_i(i, j) = \sum_k \frac{e_{ik}\, e_{jk}}{\sum_p e_{pk}},

    the second-order out-degree proximity of Tong et al.'s DGCN (2020) (shared "parents" k), normalised by
    how many agents k influences. :math:`\mathbf{M}_i` is built sparsely from ``edge_index`` (one entry
    per pair of targets of each source; no dense :math:`N \times N`).

    Args:
        in_channels: size of each input feature.
        out_channels: size of each output feature.
        cached: cache the normalised adjacency of the first call.
        bias: add a learnable bias.
        **kwargs: of :class:`torch_geometric.nn.conv.MessagePassing`.

    Shapes:
        - **input:** node features :math:`(|\mathcal{V}|, F_{in})`, edge indices :math:`(2, |\mathcal{E}|)`,
          edge weights :math:`(|\mathcal{E}|)` *(optional)*
        - **output:** node features :math:`(|\mathcal{V}|, F_{out})`
    """

    adjacency = staticmethod(co_influenced_adjacency)


class CoInfluencingConv(_InteractionConv):
    r"""Co-influencing convolution (the paper's :math:`H_t`): agents that influence the same agent
    exchange messages.

    .. math::
        \mathbf{H}_t = \mathbf{D}_t^{-1/2} \mathbf{M}_t \mathbf{D}_t^{-1/2} \mathbf{X} \mathbf{W}_t,
        \qquad M_t(i, j) = \sum_k \frac{e_{ki}\, e_{kj}}{\sum_p e_{kp}},

    the second-order in-degree proximity of Tong et al.'s DGCN (2020) (shared "children" k), normalised by
    how many agents influence k. Built sparsely from ``edge_index``.

    Args:
        in_channels: size of each input feature.
        out_channels: size of each output feature.
        cached: cache the normalised adjacency of the first call.
        bias: add a learnable bias.
        **kwargs: of :class:`torch_geometric.nn.conv.MessagePassing`.

    Shapes:
        - **input:** node features :math:`(|\mathcal{V}|, F_{in})`, edge indices :math:`(2, |\mathcal{E}|)`,
          edge weights :math:`(|\mathcal{E}|)` *(optional)*
        - **output:** node features :math:`(|\mathcal{V}|, F_{out})`
    """

    adjacency = staticmethod(co_influencing_adjacency)
