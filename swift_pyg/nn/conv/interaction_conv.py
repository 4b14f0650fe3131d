"""The three directed-interaction graph convolutions of SWIFT (paper, Interaction Reasoning)."""

from __future__ import annotations

import atexit
import sys
import tempfile
from pathlib import Path

import torch
from torch import Tensor
from torch.nn import Parameter
from torch_geometric.nn.conv import MessagePassing
from torch_geometric.nn.dense.linear import Linear
from torch_geometric.nn.inits import zeros
from torch_geometric.typing import Adj, OptTensor
from torch_geometric.utils import scatter

from ...edges import edges_of
from .adjacency import (
    co_influenced_adjacency,
    co_influencing_adjacency,
    direct_adjacency,
    inverse_power,
    merge_duplicates,
    normalize,
)


@atexit.register
def _remove_generated_propagate_modules() -> None:
    """PyG writes the ``propagate`` it generates for each ``MessagePassing`` class to a file in the temporary folder
    (once per process and class) and never removes it; at exit, the files of this package's layers go."""
    temporary = Path(tempfile.gettempdir())
    for name, module in list(sys.modules.items()):
        path = Path(getattr(module, "__file__", None) or "")
        if name.startswith(f"{__name__}_") and path.parent == temporary and path.name.startswith(name):
            path.unlink(missing_ok=True)


class _InteractionConv(MessagePassing):
    """Shared machinery: from the interaction edges, :meth:`prepare` what the layer's propagation needs
    (cached like ``GCNConv(cached=True)``), then propagate ``x W`` with :math:`D^{-1/2} M D^{-1/2}`."""

    adjacency = None  # set by subclasses: (edge_index, edge_weight, num_nodes) -> (index, weight) of M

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

    def normalized_adjacency(self, edge_index: Tensor, edge_weight: OptTensor, num_nodes: int, merged: bool = False):
        """``(index, weight)`` of the materialised D^-1/2 M D^-1/2 (index[0] = source j, index[1] = receiver i);
        ``merged``: the edges come from :func:`~swift_pyg.nn.conv.adjacency.merge_duplicates`."""
        index, weight = type(self).adjacency(edge_index, edge_weight, num_nodes, merged=merged)
        return index, normalize(index, weight, num_nodes)

    def prepare(self, edge_index: Tensor, edge_weight: OptTensor, num_nodes: int, merged: bool = False) -> tuple:
        """What :meth:`forward_prepared` needs for these edges (computed once per graph when ``cached``);
        ``merged``: as in :meth:`normalized_adjacency`."""
        if self.cached and self._cached is not None:
            return self._cached
        plan = self._plan(edge_index, edge_weight, num_nodes, merged)
        if self.cached:
            self._cached = plan
        return plan

    def _plan(self, edge_index: Tensor, edge_weight: OptTensor, num_nodes: int, merged: bool) -> tuple:
        return self.normalized_adjacency(edge_index, edge_weight, num_nodes, merged)

    def _propagate_plan(self, x: Tensor, plan: tuple) -> Tensor:
        index, weight = plan
        return self.propagate(index, x=x, edge_weight=weight)

    def forward(self, x: Tensor, edge_index: Adj, edge_weight: OptTensor = None) -> Tensor:
        """``edge_index``: ``[2, E]`` with ``edge_weight``, or a sparse ``adj_t`` (see ``edges_of``)."""
        return self.forward_prepared(x, self.prepare(*edges_of(edge_index, edge_weight), x.size(0)))

    def forward_prepared(self, x: Tensor, plan: tuple) -> Tensor:
        """The layer on a precomputed :meth:`prepare` (to share it between layers on the same graph)."""
        out = self._propagate_plan(self.lin(x), plan)
        return out if self.bias is None else out + self.bias

    def message(self, x_j: Tensor, edge_weight: Tensor) -> Tensor:
        return edge_weight.view(-1, 1) * x_j

    def __repr__(self) -> str:
        return f"{type(self).__name__}({self.in_channels}, {self.out_channels})"


class _SecondOrderConv(_InteractionConv):
    r"""Second-order layers, factorised: with :math:`A[i, j] = e_{ij}`, :math:`M_i = A \Lambda^{-1} A^\top`
    (:math:`\Lambda` the column sums) and :math:`M_t = A^\top \Lambda'^{-1} A` (row sums), so
    :math:`D^{-1/2} M D^{-1/2} X W` is two sparse propagations over the E edges (out and back through the
    shared agent k) instead of one over the up to :math:`\sum_k \deg(k)^2` entries of M. The degrees of
    M are the in- (:math:`M_i`) or out-weights (:math:`M_t`) of the nodes."""

    via_sources = True  # M_i: the shared agent k is the source of both edges; M_t: the target

    def _plan(self, edge_index: Tensor, edge_weight: OptTensor, num_nodes: int, merged: bool) -> tuple:
        edge_index, w = merge_duplicates(edge_index, edge_weight, num_nodes, merged)
        source, target = edge_index
        shared, other = (source, target) if self.via_sources else (target, source)
        degree = scatter(w, other, 0, num_nodes, reduce="sum")  # D of M
        fan = scatter(w, shared, 0, num_nodes, reduce="sum")  # sum_p e_pk (M_i) or e_kp (M_t)
        inv_sqrt, inv_fan = inverse_power(degree, -0.5), inverse_power(fan, -1.0)
        to_shared = torch.stack((other, shared))  # messages from i (or j) to the shared agent k
        return to_shared, to_shared.flip(0), w, inv_sqrt, inv_fan

    def _propagate_plan(self, x: Tensor, plan: tuple) -> Tensor:
        to_shared, from_shared, w, inv_sqrt, inv_fan = plan
        z = self.propagate(to_shared, x=x * inv_sqrt.view(-1, 1), edge_weight=w) * inv_fan.view(-1, 1)
        return self.propagate(from_shared, x=z, edge_weight=w) * inv_sqrt.view(-1, 1)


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
          *(optional)*; or a sparse ``adj_t`` :math:`(|\mathcal{V}|, |\mathcal{V}|)` (``torch.sparse`` or
          ``SparseTensor``, entry [i, j] the weight of j -> i, as ``GCNConv`` reads it)
        - **output:** node features :math:`(|\mathcal{V}|, F_{out})`
    """

    adjacency = staticmethod(direct_adjacency)


class CoInfluencedConv(_SecondOrderConv):
    r"""Co-influenced convolution (the paper's :math:`H_i`): agents influenced by the same agent exchange
    messages.

    .. math::
        \mathbf{H}_i = \mathbf{D}_i^{-1/2} \mathbf{M}_i \mathbf{D}_i^{-1/2} \mathbf{X} \mathbf{W}_i,
        \qquad M_i(i, j) = \sum_k \frac{e_{ik}\, e_{jk}}{\sum_p e_{pk}},

    the second-order out-degree proximity of Tong et al.'s DGCN (2020) (shared "parents" k), normalised by
    how many agents k influences. Computed sparsely from ``edge_index`` as two propagations over the edges
    (:math:`\mathbf{M}_i = \mathbf{A} \Lambda^{-1} \mathbf{A}^\top`, never materialised);
    :meth:`normalized_adjacency` gives the explicit matrix.

    Self-loops: the sum runs over every k, so with the paper's :math:`e_{ii} = 1` in ``edge_index`` (SWIFT's
    E_le) the terms k = i and k = j bring in the first-order proximities
    :math:`e_{ji} / \sum_p e_{pi}` and :math:`e_{ij} / \sum_p e_{pj}`, and every
    agent keeps a share of its own features, as DGCN adds self-loops before its second-order proximities.
    No loop is added where ``edge_index`` has none.

    Args:
        in_channels: size of each input feature.
        out_channels: size of each output feature.
        cached: cache the normalised adjacency of the first call.
        bias: add a learnable bias.
        **kwargs: of :class:`torch_geometric.nn.conv.MessagePassing`.

    Shapes:
        - **input:** node features :math:`(|\mathcal{V}|, F_{in})`, edge indices :math:`(2, |\mathcal{E}|)`,
          edge weights :math:`(|\mathcal{E}|)` *(optional)*, or a sparse ``adj_t`` as for
          :class:`DirectInteractionConv`
        - **output:** node features :math:`(|\mathcal{V}|, F_{out})`
    """

    adjacency = staticmethod(co_influenced_adjacency)


class CoInfluencingConv(_SecondOrderConv):
    r"""Co-influencing convolution (the paper's :math:`H_t`): agents that influence the same agent
    exchange messages.

    .. math::
        \mathbf{H}_t = \mathbf{D}_t^{-1/2} \mathbf{M}_t \mathbf{D}_t^{-1/2} \mathbf{X} \mathbf{W}_t,
        \qquad M_t(i, j) = \sum_k \frac{e_{ki}\, e_{kj}}{\sum_p e_{kp}},

    the second-order in-degree proximity of Tong et al.'s DGCN (2020) (shared "children" k), normalised by
    how many agents influence k. Computed sparsely as two propagations over the edges
    (:math:`\mathbf{M}_t = \mathbf{A}^\top \Lambda'^{-1} \mathbf{A}`).

    Self-loops: the sum runs over every k, so with the paper's :math:`e_{ii} = 1` in ``edge_index`` (SWIFT's
    E_le) the terms k = i and k = j bring in the first-order proximities
    :math:`e_{ij} / \sum_p e_{ip}` and :math:`e_{ji} / \sum_p e_{jp}`, and every
    agent keeps a share of its own features, as DGCN adds self-loops before its second-order proximities.
    No loop is added where ``edge_index`` has none.

    Args:
        in_channels: size of each input feature.
        out_channels: size of each output feature.
        cached: cache the normalised adjacency of the first call.
        bias: add a learnable bias.
        **kwargs: of :class:`torch_geometric.nn.conv.MessagePassing`.

    Shapes:
        - **input:** node features :math:`(|\mathcal{V}|, F_{in})`, edge indices :math:`(2, |\mathcal{E}|)`,
          edge weights :math:`(|\mathcal{E}|)` *(optional)*, or a sparse ``adj_t`` as for
          :class:`DirectInteractionConv`
        - **output:** node features :math:`(|\mathcal{V}|, F_{out})`
    """

    adjacency = staticmethod(co_influencing_adjacency)
    via_sources = False
