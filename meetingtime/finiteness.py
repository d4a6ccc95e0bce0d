"""Which pairs of starting nodes meet in finite expected time (Theorem 1).

The product chain moves the pair ``(i, j)`` (pursuer at ``i``, evader at ``j``) to
``(k, h)`` with probability ``P_p[i, k] P_e[j, h]``; it stops on the diagonal ``k = h``.
Theorem 1 (iii) says that *all* meeting times are finite iff every pair has a walk to the
diagonal in this Kronecker graph.  Pair by pair, ``M[i, j] < inf`` iff the walk started
at ``(i, j)`` hits the diagonal with probability one, which in a finite chain holds iff
every off-diagonal pair reachable from ``(i, j)`` (before meeting) still has a walk to the
diagonal.  Both conditions are decided here by graph search, never by a failed solve.
"""

from __future__ import annotations

from math import gcd

import numpy as np
import scipy.sparse as sp

from .chains import ChainStructure, _support, chain_structure

__all__ = ["finite_pairs"]


def _predecessors(Sp: sp.csr_array, Se: sp.csr_array, frontier: np.ndarray) -> np.ndarray:
    """Pairs (i, j) with a one-step transition into a frontier pair:
    the support of ``Sp F Se^T`` for the frontier indicator ``F``."""
    n = Sp.shape[0]
    rows, cols = frontier
    F = sp.csr_array((np.ones(rows.size), (rows, cols)), shape=(n, n))
    pred = (Sp @ F @ Se.T).tocoo()
    return np.vstack([pred.row, pred.col])


def _backward_closure(Sp, Se, seeds: np.ndarray, mark: np.ndarray):
    """Mark every pair that has a walk into ``seeds``; walks pass only through
    off-diagonal pairs (meeting ends the walk).  ``mark`` is updated in place."""
    frontier = seeds
    while frontier.shape[1]:
        pred = _predecessors(Sp, Se, frontier)
        new = ~mark[pred[0], pred[1]]
        pred = pred[:, new]
        if not pred.shape[1]:
            break
        pred = np.unique(pred, axis=1)
        mark[pred[0], pred[1]] = True
        frontier = pred[:, pred[0] != pred[1]]
    return mark


def _irreducible_with_loop(P, max_n: int = 100) -> bool:
    """True if the dense ``P`` (``n <= max_n``) is irreducible and has a self-loop (hence
    aperiodic): transitive closure by ``ceil(log2 n)`` squarings of ``I + S``.  False
    means "not shown" (the caller falls back to :func:`chain_structure`)."""
    if sp.issparse(P) or P.shape[0] > max_n:
        return False
    S = np.asarray(P) > 0
    if not S.diagonal().any():
        return False
    R = (S | np.eye(S.shape[0], dtype=bool)).astype(np.float64)
    for _ in range(max(1, int(np.ceil(np.log2(S.shape[0]))))):
        R = np.minimum(R @ R, 1.0)
    return bool(R.min() > 0)


def finite_pairs(P_p, P_e, *, structure_e: ChainStructure | None = None) -> np.ndarray:
    """Boolean ``(n, n)`` mask, true where the meeting time ``M[i, j]`` is finite.

    Fast path: if both chains are irreducible and ``gcd(period(P_p), period(P_e)) = 1``
    the product chain is irreducible, so every pair reaches the diagonal and all meeting
    times are finite.  Otherwise two backward searches over the Kronecker graph, each
    costing at most ``O(nnz(P_p) nnz(P_e))`` (done with sparse products, never forming the
    Kronecker matrix): first from the diagonal (pairs that *can* meet), then from the pairs
    that cannot (pairs that can reach one of those before meeting have infinite mean).
    ``structure_e``: ``chain_structure(P_e)`` if already known (an optimizer's fixed
    evader).
    """
    n = P_p.shape[0]
    se = chain_structure(P_e) if structure_e is None else structure_e
    if se.irreducible and _irreducible_with_loop(P_p):  # period 1: no class search
        return np.ones((n, n), dtype=bool)
    sp_p = chain_structure(P_p)
    if sp_p.irreducible and se.irreducible and gcd(sp_p.periods[0], se.periods[0]) == 1:
        return np.ones((n, n), dtype=bool)
    Sp, Se = _support(P_p), _support(P_e)
    diag = np.vstack([np.arange(n), np.arange(n)])
    can_meet = _backward_closure(Sp, Se, diag, np.zeros((n, n), dtype=bool))
    cannot = ~can_meet
    np.fill_diagonal(cannot, False)  # a diagonal pair that cannot meet again is handled below
    bad_off = np.vstack(np.nonzero(cannot))
    infinite = cannot.copy()
    if bad_off.shape[1]:
        infinite = _backward_closure(Sp, Se, bad_off, infinite)
    # A diagonal pair (i, i) never re-meets iff it cannot meet at all, or it may step to an
    # off-diagonal pair of infinite mean.
    d = np.arange(n)
    infinite[d, d] |= ~can_meet[d, d]
    return ~infinite
