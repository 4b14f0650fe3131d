r"""Batched simulated annealing of Algorithm 1: every agent of every scene optimises its connected set at once.

Each of the H iterations makes one proposal per agent (add a non-member, remove a member, or swap one for
the other, uniformly among the moves available), evaluates its cost change and accepts it by the
Metropolis rule :math:`\min(1, \exp(-\Delta / T_k))` with :math:`T_k = \eta^k T^0`. All of this is tensor
operations over ``[B * N, N]``; nothing loops over agents or scenes.

Incremental updates: for every agent i and every other agent w the state keeps the distance from w to its
nearest and second-nearest source (:math:`\mathcal{N}(i) \cup \{i\}`), which source is nearest, and for
every source j the isolation it saves, :math:`G_{ij} = \sum_{w: \text{nearest}(w) = j} (d_2(w) - d_1(w))`.
A removal's cost change is then :math:`\beta G_{ij}` (O(1)); an addition of k costs O(N)
(:math:`\sum_w \min(d_1(w), \phi(w, k))`), a swap O(N) as well; nothing recomputes the minimum over the
set. After an accepted move, that agent's state is rebuilt from its short member list in
O(N |N(i)|).

On the CPU the same chains run fused in :mod:`swift_pyg.kernels` (one thread-local state per agent, the
same moves, costs and draws from the same generator), faster than the tensor loop
(``benchmarks/smallworld_sa.py``), which serves
CUDA and ``return_trace`` and is the reference of the tests (``SWIFT_PYG_CPU_KERNEL=0`` forces it).

The schedule's defaults, where the paper gives none (:class:`AnnealSchedule`): :math:`T^0 = 1` (distances
are dimensionless, see :mod:`.distance`, so typical cost changes are of order 0.1-10), :math:`\eta = 0.98`,
:math:`H = 300` (final temperature :math:`\approx 2 \cdot 10^{-3}`), and the empty initial set. The cost's
weights and exponent come from :class:`~.spec.SmallWorldSpec`.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import NamedTuple

import torch
from torch import Tensor

from .. import kernels
from .cost import _as_scene, information_cost

INF = float("inf")
BIG = 1e30  # "no second source": finite, so that 0 * BIG stays 0


@dataclass(frozen=True)
class AnnealSchedule:
    """Temperature schedule and length of Algorithm 1."""

    t0: float = 1.0
    eta: float = 0.98
    iterations: int = 300
    init: str = "empty"  # "empty" or "nearest" (the nearest other agent)

    def __post_init__(self):
        if not (self.t0 > 0 and 0 < self.eta <= 1 and self.iterations >= 0):
            raise ValueError(f"need t0 > 0, 0 < eta <= 1 and iterations >= 0, got {self}")
        if self.init not in ("empty", "nearest"):
            raise ValueError(f"init must be 'empty' or 'nearest', got {self.init!r}")


def _initial_members(dist: Tensor, valid: Tensor, init: str) -> Tensor:
    b, n, _ = dist.shape
    members = torch.zeros(b, n, n, dtype=torch.bool, device=dist.device)
    if init == "nearest":
        eye = torch.eye(n, dtype=torch.bool, device=dist.device)
        pair = valid[:, :, None] & valid[:, None, :] & ~eye
        nearest = dist.masked_fill(~pair, INF).argmin(-1)
        members.scatter_(2, nearest[..., None], True)
        members &= pair.any(-1, keepdim=True)
    return members


def _nearest_sources(
    rows: Tensor,
    order: Tensor,
    n_members: Tensor,
    self_index: Tensor,
    dist_cols: Tensor,
    scene_base: Tensor,
    blank: int,
):
    """Distance to the nearest and second-nearest source (members and the agent) of every w, the nearest
    source, and the isolation each source saves, for the given rows, from their compact member lists:
    O(len(rows) * (|N(i)| + 1) * N). ``dist_cols[blank]`` is a row of BIG (no second source)."""
    width = int(n_members[rows].max()) if len(rows) else 0
    src = torch.cat((order[rows, :width], self_index[rows, None]), 1)  # [A, K + 1]
    used = torch.arange(width + 1, device=order.device) < n_members[rows, None]
    used[:, -1] = True
    lookup = torch.where(used, scene_base[rows, None] + src, blank)
    to_w = dist_cols.index_select(0, lookup.reshape(-1)).reshape(*lookup.shape, -1)  # [A, K + 1, N]
    near1, pos1 = to_w.min(1)
    to_w.scatter_(1, pos1[:, None], BIG)
    near2 = to_w.amin(1)
    arg1 = src.gather(1, pos1)
    saving = torch.zeros_like(near1).scatter_add_(1, arg1, near2 - near1)
    return near1, arg1.int(), near2, saving


@dataclass
class _Chains:
    """The annealing chains of every row (agent) of ``[B * N]``: the fixed tables and the state that the moves
    update in place (see the module docstring).

    Tables: ``dist_cols [rows + 1, N]`` (row (b, k): distances to agent k of its scene; the extra last row
    ``blank`` all BIG), ``connection [rows, N]`` (phi^varphi), ``scene_base`` and ``self_index [rows]``, the
    weights ``a``, ``bt [rows]``, the scene size ``n``. State: ``order [rows, N]`` (members first, then
    candidates, then the agent and padding), the float counts ``n_members``, ``n_candidates``, the
    nearest-source tables ``near1``, ``arg1``, ``near2``, ``saving`` and the costs ``conn``, ``iso``, ``cost``.
    """

    dist_cols: Tensor
    connection: Tensor
    scene_base: Tensor
    self_index: Tensor
    a: Tensor
    bt: Tensor
    n: int
    order: Tensor
    n_members: Tensor
    n_candidates: Tensor
    near1: Tensor = None
    arg1: Tensor = None
    near2: Tensor = None
    saving: Tensor = None
    conn: Tensor = None
    iso: Tensor = None
    cost: Tensor = None

    @property
    def blank(self) -> int:
        return self.dist_cols.size(0) - 1

    def refresh(self, rows: Tensor) -> None:
        """Rebuild the nearest-source tables of ``rows`` from their member lists."""
        tables = _nearest_sources(rows, self.order, self.n_members, self.self_index, self.dist_cols,
                                  self.scene_base, self.blank)  # fmt: skip
        if self.near1 is None:
            self.near1, self.arg1, self.near2, self.saving = tables
        else:
            self.near1[rows], self.arg1[rows], self.near2[rows], self.saving[rows] = tables


def _chains(dist: Tensor, valid: Tensor, alpha, beta, varphi: float, init: str) -> _Chains:
    """The chains of every agent at its initial set (``init``)."""
    b, n, _ = dist.shape
    device, dtype = dist.device, dist.dtype
    rows = b * n
    r = torch.arange(rows, device=device)
    scene, self_index = r // n, r % n
    row_valid = valid.reshape(rows)
    n_valid = valid.sum(-1)[scene]  # valid agents are the first slots of a dense batch
    is_self = torch.zeros(rows, n, dtype=torch.bool, device=device)
    is_self[r, self_index] = True
    dist_cols = dist.transpose(1, 2).reshape(rows, n)  # row (b, k) -> dist[b, :, k]
    # An extra all-BIG row: the "distances to k" of rows that add nobody, and of unused member slots.
    dist_cols = torch.cat((dist_cols, dist_cols.new_full((1, n), BIG)))
    a, bt = (_as_scene(w, dist).expand(b, n).reshape(rows) for w in (alpha, beta))
    members = _initial_members(dist, valid, init).reshape(rows, n)
    n_members = members.sum(-1).to(dtype)
    # order[r] lists row r's members first, then its candidates (other valid agents), then the agent and
    # the padding; moves swap entries, so members and candidates are drawn in O(1).
    group = torch.where(members, 0, torch.where(is_self | ~valid[scene], 2, 1))
    chains = _Chains(
        dist_cols, dist.pow(varphi).reshape(rows, n), scene * n, self_index, a, bt, n,
        order=torch.sort(group, dim=-1, stable=True).indices,
        n_members=n_members,
        n_candidates=(n_valid - 1 - n_members) * row_valid,
    )  # fmt: skip
    chains.refresh(r)
    chains.conn = (chains.connection * members).sum(-1)
    chains.iso = chains.near1.sum(-1)
    chains.cost = (a * chains.conn + bt * chains.iso) * row_valid
    return chains


class _Proposal(NamedTuple):
    """One proposal per row: the Metropolis decision, the move's kind, the order positions of j (a member) and
    k (a candidate), and the costs after the move."""

    accept: Tensor
    remove: Tensor
    add: Tensor
    swap: Tensor
    j_pos: Tensor
    k_pos: Tensor
    conn: Tensor
    iso: Tensor
    cost: Tensor


def _propose(c: _Chains, u_member, u_candidate, u_accept, want_remove, want_add, temperature: float) -> _Proposal:
    """One proposal per row and its Metropolis decision (see the module docstring); all rows at once.

    Counts are float tensors, which saves dtype conversions in this hot path."""
    has_member, has_candidate = c.n_members > 0, c.n_candidates > 0
    remove = has_member & (want_remove | ~has_candidate)
    add = has_candidate & (want_add | ~has_member)
    can_move = remove | add
    swap = remove & add
    j_pos = (u_member * c.n_members).long().clamp_(max=c.n - 1)
    k_pos = (u_candidate * c.n_candidates + c.n_members).long().clamp_(max=c.n - 1)
    jk = c.order.gather(1, torch.stack((j_pos, k_pos), 1))
    j, k = jk[:, 0], jk[:, 1]
    # Isolation after the move: add k (every w takes the min with phi(w, k)), remove j (the saving of j
    # comes back), or swap (w whose nearest source was j fall back to their second, then add k).
    to_k = c.dist_cols.index_select(0, torch.where(add, c.scene_base + k, c.blank))
    removed = c.iso + c.saving.gather(1, j[:, None]).squeeze(1)
    iso_new = torch.where(remove, removed, torch.minimum(c.near1, to_k).sum(-1))
    sw = swap.nonzero().squeeze(-1)
    if len(sw):  # swaps: on those rows only
        hit = c.arg1.index_select(0, sw) == j.int()[sw, None]
        base = torch.maximum(c.near1.index_select(0, sw), c.near2.index_select(0, sw) * hit)
        iso_new[sw] = torch.minimum(base, to_k.index_select(0, sw)).sum(-1)
    conn_jk = c.connection.gather(1, jk)
    zero = torch.zeros_like(c.conn)
    conn_new = c.conn - torch.where(remove, conn_jk[:, 0], zero) + torch.where(add, conn_jk[:, 1], zero)
    cost_new = c.a * conn_new + c.bt * iso_new
    # Metropolis: u_accept holds -log(u), so this is u < exp(-delta / T) (always when delta < 0).
    accept = can_move & (cost_new - c.cost < temperature * u_accept)
    return _Proposal(accept, remove, add, swap, j_pos, k_pos, conn_new, iso_new, cost_new)


def _apply(c: _Chains, p: _Proposal) -> None:
    """The accepted moves of ``p``: exchange two entries of ``order`` (add: k and the first candidate; remove: j
    and the last member; swap: j and k), update the counts and costs, rebuild the moved rows' tables."""
    dtype = c.n_members.dtype
    pos_a = torch.where(p.remove, p.j_pos, p.k_pos)
    pos_b = torch.where(p.swap, p.k_pos, torch.where(p.add, c.n_members, c.n_members - 1).long())
    change = (p.accept & p.add).to(dtype) - (p.accept & p.remove).to(dtype)
    c.n_members, c.n_candidates = c.n_members + change, c.n_candidates - change
    c.conn, c.iso, c.cost = (torch.where(p.accept, new, old) for new, old in ((p.conn, c.conn), (p.iso, c.iso),
                                                                             (p.cost, c.cost)))  # fmt: skip
    acc = p.accept.nonzero().squeeze(-1)
    if len(acc):
        pa, pb = pos_a[acc], pos_b[acc]
        va, vb = c.order[acc, pa], c.order[acc, pb]
        c.order[acc, pa], c.order[acc, pb] = vb, va
        c.refresh(acc)


def _run_fused(c: _Chains, temperatures: Tensor, iterations: int, generator) -> None:
    """The same chains in the fused CPU kernel (:mod:`swift_pyg.kernels`), with the same draws; ``c``'s order,
    counts and costs are updated in place."""
    rows, dtype, device = c.order.size(0), c.dist_cols.dtype, c.dist_cols.device
    if iterations:
        blocks = _draw_blocks(iterations, rows, generator, device, dtype)
        draws = [torch.cat(parts).contiguous() for parts in zip(*blocks, strict=True)]
    else:
        draws = [torch.empty(0, rows, dtype=t) for t in (dtype,) * 3 + (torch.bool,) * 2]
    c.order, c.n_members, c.n_candidates = c.order.contiguous(), c.n_members.contiguous(), c.n_candidates.contiguous()
    kernels.load().anneal(
        c.dist_cols.contiguous(), c.connection.contiguous(), c.order, c.n_members, c.n_candidates,
        c.conn.contiguous(), c.iso.contiguous(), c.cost.contiguous(), c.a.contiguous(), c.bt.contiguous(),
        c.self_index, c.scene_base, temperatures, *draws, BIG,
    )  # fmt: skip


def _draw_blocks(iterations: int, rows: int, generator, device, dtype, block: int = 50):
    """The random numbers of the iterations, ``block`` iterations at a time (bounded memory): ``u_member,
    u_candidate, u_accept`` (-log u, for the Metropolis test), ``pick_remove, pick_add``, each
    ``[block, rows]``."""
    for start in range(0, iterations, block):
        u = torch.rand(min(block, iterations - start), 4, rows, generator=generator, device=device, dtype=dtype)
        u[:, 2].log_().neg_()
        # Move: add, remove or swap, a third of the draws each; where a move is not available the other
        # one is taken, which keeps the choice uniform among the available moves.
        third = u[:, 3] * 3
        yield u[:, 0], u[:, 1], u[:, 2], third >= 1, (third < 1) | (third >= 2)


def _draws(iterations: int, rows: int, generator, device, dtype):
    """The random numbers of each iteration in turn (see :func:`_draw_blocks`)."""
    for block in _draw_blocks(iterations, rows, generator, device, dtype):
        for k in range(block[0].size(0)):
            yield tuple(t[k] for t in block)


def anneal(
    dist: Tensor,
    valid: Tensor | None,
    alpha,
    beta,
    varphi: float,
    schedule: AnnealSchedule = AnnealSchedule(),
    generator: torch.Generator | None = None,
    return_trace: bool = False,
):
    """Run Algorithm 1 for all agents of all scenes.

    Args:
        dist: ``[B, N, N]`` dimensionless distances (:func:`~.distance.scene_distances`).
        valid: ``[B, N]`` real agents (padding takes no part).
        alpha, beta: weights of the connection and isolation costs, scalars or per scene ``[B]``.
        varphi: connection-cost exponent.
        schedule: :class:`AnnealSchedule`.
        generator: a ``torch.Generator`` on ``dist``'s device, for reproducible runs.
        return_trace: also return the ``[H + 1, B, N]`` cost after each iteration.

    Returns:
        ``connected [B, N, N]`` (``connected[b, i, j]``: j in N*(i)) and the final cost ``[B, N]``
        (and the trace).
    """
    if dist.ndim != 3 or dist.size(1) != dist.size(2):
        raise ValueError(f"dist must be [B, N, N], got {tuple(dist.shape)}")
    b, n, _ = dist.shape
    device, dtype = dist.device, dist.dtype
    valid = torch.ones(b, n, dtype=torch.bool, device=device) if valid is None else valid
    if torch.isnan(dist[valid[:, :, None] & valid[:, None, :]]).any():
        raise ValueError("dist holds NaN distances between valid agents")
    if not (valid == (torch.arange(n, device=device) < valid.sum(-1, keepdim=True))).all():
        raise ValueError("valid must mark the first slots of each scene (as torch_geometric's to_dense_batch)")
    # phi(i, i) = 0 exactly (cdist's fast mode leaves ~1e-3), and 0 to and from padding, so that the
    # nearest-source distance of a source, of the agent itself and of padding is 0: summing it over all
    # columns counts exactly the isolation cost of the non-members.
    pair = valid[:, :, None] & valid[:, None, :]
    dist = dist.masked_fill(~pair | torch.eye(n, dtype=torch.bool, device=device), 0.0)
    chains = _chains(dist, valid, alpha, beta, varphi, schedule.init)
    trace = [chains.cost.clone()] if return_trace else None
    temperatures = schedule.t0 * schedule.eta ** torch.arange(schedule.iterations, dtype=torch.float64)
    if kernels.available(dist) and not return_trace:
        _run_fused(chains, temperatures, schedule.iterations, generator)
    else:
        draws = _draws(schedule.iterations, chains.order.size(0), generator, device, dtype)
        for temperature, draw in zip(temperatures.tolist(), draws, strict=True):
            _apply(chains, _propose(chains, *draw, temperature))
            if return_trace:
                trace.append(chains.cost.clone())
    slots = torch.arange(n, device=device)
    members = torch.zeros_like(chains.order, dtype=torch.bool)
    members.scatter_(1, chains.order, slots < chains.n_members[:, None])
    connected = members.reshape(b, n, n)
    final = information_cost(dist, connected, alpha, beta, varphi, valid)
    return (connected, final, torch.stack(trace).reshape(-1, b, n)) if return_trace else (connected, final)
