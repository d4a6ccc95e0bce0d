r"""Relinking local minima patch by patch: the best of several runs' ends, combined.

At the floor of the deepest 20 x 20 funnel the local minima found so far share one
*direction field* (each node's most likely successor, ``argmax`` of its row): the best
known chains and the ends of ten-minute searches in it have the same field, and they
differ from one another in a few *patches* only — groups of adjacent nodes whose
rows differ (the small sideways weights of a lane) while every other row agrees to
rounding.  The objective is close to additive over the patches: moving each patch of one
minimum into another changes ``F`` by about its share of their difference
(``meetingtime bench relink``).  So the best of two minima is not their best
combination: each patch may be better in the worse one.

:func:`relink` takes the better chain ``A`` and, for each patch ``S`` where another chain
``B`` differs (:func:`difference_patches`), solves locally from ``A`` with the rows of
``B`` on ``S`` (:func:`transplant`); a verified minimum lower than ``A`` replaces it
(greedy, in the order of the patches, later transplants onto the improved chain).  It is
the recombination step of path relinking and scatter search (Glover, Laguna & Martí 2000),
with the patches as the components a solution is made of.

The patches: nodes ``u`` with ``||A[u] - B[u]||_1 > tol`` (default ``0.05``), grown by
``grow`` graph steps (default 1: the rows next to a changed row carry its flow), split into
the connected components of the graph they induce.  The transplanted rows are rebalanced
to a feasible chain (:func:`solvers.result.restore_feasibility`, the flows
``Π_p P`` scaled to row and column sums ``π_p``), which changes the rows outside ``S`` to
rounding only when ``B``'s rows on ``S`` carry the same flow in and out.
"""

from __future__ import annotations

import time

import numpy as np
import scipy.sparse as sp
from scipy.sparse.csgraph import connected_components

from meetingtime import InvalidOptionError, PursuerProblem

from .cutoff import check_cutoff, cutoff_thresholds, cutoff_tiers
from .result import DesignResult, restore_feasibility

__all__ = ["difference_patches", "direction_field", "field_cycles", "relink", "transplant"]

#: a transplant's minimum replaces the chain only if lower by this (relative)
RELINK_RTOL = 1e-9


def direction_field(P: np.ndarray) -> np.ndarray:
    """Each node's most likely successor, ``argmax_v P[u, v]`` (the lowest ``v`` on a tie)."""
    return np.asarray(P, float).argmax(axis=1)


def field_cycles(P: np.ndarray) -> dict:
    """The direction field of ``P`` (:func:`direction_field`) as a map of the nodes into
    themselves: its cycles and what hangs off them.

    Returns
    -------
    dict
        ``cycles``: the lengths of its cycles, ascending (a node whose most likely
        successor is itself is a cycle of length 1); ``off``: the nodes on no cycle (trees
        leading into one); ``sources``: the nodes that are no node's most likely successor.
        ``off == 0`` exactly when the field is a permutation, a cover of the nodes by cycles.
    """
    sigma = direction_field(P)
    n = sigma.size
    state = np.zeros(n, dtype=int)  # 0 new, 1 on the current path, 2 done
    cycles = []
    for u in range(n):
        path, x = [], u
        while state[x] == 0:
            state[x] = 1
            path.append(x)
            x = int(sigma[x])
        if state[x] == 1:  # the path closed on itself: a new cycle
            cycles.append(len(path) - path.index(x))
        state[path] = 2
    return {"cycles": sorted(cycles), "off": n - sum(cycles),
            "sources": int(n - np.unique(sigma).size)}


def difference_patches(problem: PursuerProblem, P_a: np.ndarray, P_b: np.ndarray,
                       tol: float = 0.05, grow: int = 1) -> list[np.ndarray]:
    """The patches where the chains ``P_a`` and ``P_b`` differ (module docstring).

    Returns
    -------
    list of ndarray of int
        The node sets, each sorted, largest first (ties: by their first node); empty when
        no row differs by more than ``tol`` in L1.
    """
    P_a, P_b = np.asarray(P_a, float), np.asarray(P_b, float)
    n = problem.n
    if P_a.shape != (n, n) or P_b.shape != (n, n):
        raise InvalidOptionError(f"the chains must be {n} x {n}, not {P_a.shape} and "
                                 f"{P_b.shape}")
    if not tol >= 0 or int(grow) < 0:
        raise InvalidOptionError(f"tol must be >= 0 and grow >= 0, not {tol!r}, {grow!r}")
    adj = np.asarray(problem.adjacency, bool)
    mask = np.abs(P_a - P_b).sum(axis=1) > tol
    for _ in range(int(grow)):
        mask = mask | adj[:, mask].any(axis=1)
    nodes = np.flatnonzero(mask)
    if nodes.size == 0:
        return []
    _, label = connected_components(sp.csr_array(adj[np.ix_(nodes, nodes)]), directed=False)
    patches = [nodes[label == c] for c in np.unique(label)]
    return sorted(patches, key=lambda s: (-s.size, int(s[0])))


def transplant(problem: PursuerProblem, P_a: np.ndarray, P_b: np.ndarray,
               nodes) -> np.ndarray:
    """The edge vector of ``P_a`` with the rows ``nodes`` of ``P_b``, made feasible
    (:func:`solvers.result.restore_feasibility`)."""
    C = np.array(P_a, float)
    idx = np.asarray(nodes, int)
    C[idx] = np.asarray(P_b, float)[idx]
    return restore_feasibility(problem, problem.from_matrix(C), iters=100_000)


def _verified(res: DesignResult) -> bool:
    return bool(res.success and res.verification.feasible and np.isfinite(res.objective))


def relink(problem: PursuerProblem, local, best: DesignResult, others, *,
           time_limit: float | None = None, tol: float = 0.05, grow: int = 1,
           cutoff=None) -> DesignResult:
    """Relink ``best`` with each chain of ``others``, patch by patch (module docstring).

    Parameters
    ----------
    local : callable
        ``local(x0, time_limit) -> DesignResult`` (one run of a design method); with
        ``cutoff``, ``local(x0, time_limit, cutoff=...)`` as in
        :func:`solvers.hopping.basin_hopping`.
    best : DesignResult
        The chain to improve (a verified result).
    others : sequence of DesignResult or ndarray
        The chains whose patches are tried (results, or ``n x n`` matrices).
    time_limit : float, optional
        Wall-clock budget of all the transplants' solves; none begins after it.
    tol, grow : float, int
        The patches (:func:`difference_patches`).
    cutoff : tuple, optional
        A hop cutoff (:func:`meetingtime.solvers.cutoff.check_cutoff`, tiers allowed): each solve is
        cut relative to the current chain's objective, as a hop is relative to the
        incumbent.

    Returns
    -------
    DesignResult
        The lowest verified chain, ``best`` itself if no transplant lowered it, with
        ``best``'s ``extras`` and ``extras["relink"]``: ``tried``, ``accepted``,
        ``seconds`` and ``history`` (one record per transplant: ``other``, ``patch``
        size, ``objective``, ``status``, ``accepted``, ``best``, ``seconds`` since the
        start).
    """

    tiers = cutoff_tiers(check_cutoff(cutoff))[0]
    t0 = time.perf_counter()
    extras = dict(best.extras)
    history: list[dict] = []

    def left() -> float | None:
        return None if time_limit is None else time_limit - (time.perf_counter() - t0)

    for j, other in enumerate(others):
        P_b = other.P if isinstance(other, DesignResult) else np.asarray(other, float)
        for S in difference_patches(problem, best.P, P_b, tol, grow):
            if left() is not None and left() <= 0:
                break
            x0 = transplant(problem, best.P, P_b, S)
            cut = {"cutoff": cutoff_thresholds(tiers, best.objective)} if tiers else {}
            res = local(x0, left(), **cut)
            ok = _verified(res) and res.objective < best.objective * (1 - RELINK_RTOL)
            if ok:
                best = res
            history.append({"other": j, "patch": int(S.size), "objective": res.objective,
                            "status": res.status, "accepted": ok, "best": best.objective,
                            "seconds": time.perf_counter() - t0})
    best.extras = {**extras, "relink": {
        "tried": len(history), "accepted": sum(h["accepted"] for h in history),
        "seconds": time.perf_counter() - t0, "history": history}}
    return best
