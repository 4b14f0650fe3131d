"""Oracles for the batched annealer: Algorithm 1 one agent and one proposal at a time, and exhaustive search.

Both take one scene's ``[N, N]`` dimensionless distances as numpy arrays and follow the cost of
:mod:`.cost` (the agent is a source of its own information and not a term of the isolation sum).
"""

from __future__ import annotations

import itertools

import numpy as np

from .anneal import AnnealSchedule


def agent_cost(dist: np.ndarray, i: int, members, alpha: float, beta: float, varphi: float) -> float:
    r""":math:`\mathcal{J}(v_i)` of one agent for the member list ``members`` (numpy over the set).

    ``dist`` must have a zero diagonal: the sources' own terms of the minimum are then 0, so summing the
    nearest-source distance over every agent is the isolation sum over the non-members.
    """
    sources = list(members) + [i]
    connection = np.sum(dist[i, members] ** varphi) if len(members) else 0.0
    return float(alpha * connection + beta * dist[:, sources].min(1).sum())


def anneal_reference(
    dist: np.ndarray,
    alpha: float,
    beta: float,
    varphi: float,
    schedule: AnnealSchedule = AnnealSchedule(),
    rng: np.random.Generator | None = None,
):
    """Algorithm 1 for every agent of one scene, one agent at a time and one proposal at a time.

    The moves and their probabilities are those of :func:`~.anneal.anneal` (add, remove or swap, uniform
    among the available ones; the member and the candidate uniform). Returns ``connected [N, N]`` and
    the final costs ``[N]``.
    """
    rng = np.random.default_rng() if rng is None else rng
    dist = np.array(dist, dtype=np.float64)
    np.fill_diagonal(dist, 0.0)
    n = len(dist)
    connected = np.zeros((n, n), dtype=bool)
    costs = np.zeros(n)
    for i in range(n):
        others = [w for w in range(n) if w != i]
        members = []
        if schedule.init == "nearest" and others:
            members = [others[int(np.argmin(dist[i, others]))]]
        candidates = [w for w in others if w not in members]
        cost = agent_cost(dist, i, members, alpha, beta, varphi)
        temperature = schedule.t0
        for u_move, u_member, u_candidate, u_accept in rng.random((schedule.iterations, 4)):
            moves = [m for m, ok in (("add", candidates), ("remove", members), ("swap", members and candidates)) if ok]
            if not moves:
                break
            move = moves[int(u_move * len(moves))]
            new_members, new_candidates = list(members), list(candidates)
            if move != "add":  # remove or swap: a uniform member leaves
                new_candidates.append(new_members.pop(int(u_member * len(members))))
            if move != "remove":  # add or swap: a uniform candidate (of before the move) joins
                new_members.append(new_candidates.pop(int(u_candidate * len(candidates))))
            new_cost = agent_cost(dist, i, new_members, alpha, beta, varphi)
            delta = new_cost - cost
            if delta < 0 or u_accept < np.exp(-delta / temperature):
                members, candidates, cost = new_members, new_candidates, new_cost
            temperature *= schedule.eta
        connected[i, members] = True
        costs[i] = cost
    return connected, costs


def exhaustive_optimum(dist: np.ndarray, alpha: float, beta: float, varphi: float, max_agents: int = 12):
    """The exact optimum :math:`\\mathcal{J}^*` of every agent by enumerating all subsets of the others.

    Returns ``connected [N, N]`` (an optimal set per agent), ``J* [N]`` and, per agent, the sorted costs
    of all :math:`2^{N-1}` sets (for Theorem 1's :math:`|S_\\epsilon|`)."""
    n = len(dist)
    if n > max_agents:
        raise ValueError(f"exhaustive search is for scenes of at most {max_agents} agents, got {n}")
    if n == 1:
        return np.zeros((1, 1), dtype=bool), np.zeros(1), [np.zeros(1)]
    subsets = np.array(list(itertools.product((False, True), repeat=n - 1)), dtype=bool).reshape(-1, n - 1)
    connected = np.zeros((n, n), dtype=bool)
    best = np.zeros(n)
    all_costs = []
    for i in range(n):
        others = np.array([w for w in range(n) if w != i], dtype=np.int64)
        d_others = dist[np.ix_(others, others)]  # [w, j] among the others
        to_i = dist[others, i]  # [w]
        via = np.where(subsets[:, None, :], d_others[None], np.inf).min(-1)  # [S, w]
        nearest = np.minimum(via, to_i[None])
        isolation = np.where(subsets, 0.0, nearest).sum(-1)
        connection = subsets @ (dist[i, others] ** varphi)
        cost = alpha * connection + beta * isolation
        b = int(np.argmin(cost))
        connected[i, others[subsets[b]]] = True
        best[i] = cost[b]
        all_costs.append(np.sort(cost))
    return connected, best, all_costs
