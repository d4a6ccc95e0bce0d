r"""Best reversible pursuer against a reversible evader: an exact convex case.

Beyond the paper.  Let ``P_e`` be ``π_e``-reversible and restrict the pursuer to
``π_p``-reversible chains.  Then the mean meeting time is convex in ``P_p``:

    F(P_p) - 1 = b^T (I - S_OO(P_p))^{-1} b,     S = S_e ⊗ S_p,  S_x = Π_x^{1/2} P_x Π_x^{-1/2},

``O`` the off-diagonal pairs, ``b = sqrt(w_O)``, ``w = π_e ⊗ π_p``.

*Proof.*  ``K = P_e ⊗ P_p`` is reversible with respect to ``w`` (the product of two
reversible chains), so ``D_w^{1/2} K D_w^{-1/2} = S_e ⊗ S_p`` is symmetric, and so is its
principal block ``S_OO``.  By Theorem 1 the off-diagonal meeting times solve
``(I - K_OO) m_O = 1``, hence ``m_O = D_O^{-1/2} (I - S_OO)^{-1} D_O^{1/2} 1`` and
``w_O^T m_O = b^T (I - S_OO)^{-1} b``.  The diagonal terms contribute exactly 1: from
``π_p ⊗ π_e`` the pair process is stationary and the diagonal has mass ``s = Σ_k w_kk``,
so Kac's lemma gives ``E[return time to the diagonal | start on it] = 1/s``, i.e.
``Σ_k w_kk M_kk = 1`` whenever all pairs meet a.s. (NOTES.md checks this identity).  So
``F - 1 = b^T (I - S_OO)^{-1} b``.  When all meeting times are finite ``ρ(K_OO) < 1``
and ``I - S_OO`` (similar to ``I - K_OO``, symmetric) is positive definite.  The map
``P_p ↦ S_p`` is linear, hence ``P_p ↦ I - S_OO`` is affine, and the matrix-fractional
function ``(x, Y) ↦ x^T Y^{-1} x`` is jointly convex on ``Y ≻ 0``; a convex function of an
affine map is convex.  (Where some pair never meets, ``F = +∞``, the closure of the same
function, and convexity is kept as an extended-value function.)  ∎

Without the reversibility restriction on the pursuer ``S_p`` is not symmetric and convexity
fails (the issue's midpoint test: 32 failures in 300 random pairs); the unrestricted optimum
can be much lower, so this optimum is an *upper bound* and a warm start for the nonconvex
problem, and the *global* optimum over reversible pursuers.

Two methods: ``"sdp"`` (cvxpy ``matrix_frac``, an LMI of size ``n(n-1) + 1``), exact but
``O(n^6)``-ish; ``"mirror"``: entropic mirror descent on the symmetric edge flows
``F = Π_p P_p`` (each step ``F ← Sinkhorn_π(F ⊙ exp(-η ∇_F))``, a Bregman projection onto
the flows with marginals ``π_p``, which keeps ``F`` symmetric), with the adjoint gradient of
the core and a backtracking step, scaling to hundreds of nodes.
"""

from __future__ import annotations

import time

import numpy as np
import scipy.sparse as sp

from meetingtime import (
    MeetingTimeError,
    MemoryBudgetError,
    PursuerProblem,
    UnknownMethodError,
    is_reversible,
    mean_meeting_time,
    validate_chain,
)
from meetingtime.graphs import as_adjacency
from meetingtime.linsolve.base import default_memory_limit

from ._common import ChainResult, check_pi, cleaned_chain
from .kemeny import _reversible_variable, _solve
from .mirror import entropic_mirror_descent

__all__ = ["best_reversible_pursuer", "reversible_objective"]


def _symmetrised(P, pi):
    r = np.sqrt(pi)
    return (r[:, None] * P) / r[None, :]


def reversible_objective(P_p, P_e, pi_p, pi_e) -> float:
    """``1 + b^T (I - S_OO)^{-1} b`` evaluated densely (the convex form; for tests)."""
    n = P_p.shape[0]
    S = np.kron(_symmetrised(P_e, pi_e), _symmetrised(P_p, pi_p))
    O = ~np.eye(n, dtype=bool).ravel(order="F")
    b = np.sqrt(np.kron(pi_e, pi_p))[O]
    return float(1 + b @ np.linalg.solve(np.eye(O.sum()) - S[np.ix_(O, O)], b))


def _check_evader(P_e, A, pi_e):
    P_e = validate_chain(P_e, A, name="P_e")
    P_e = P_e.toarray() if sp.issparse(P_e) else P_e
    if not is_reversible(P_e, pi_e, tol=1e-9):
        raise MeetingTimeError("best_reversible_pursuer needs a reversible evader: "
                               "pi_e[i] P_e[i, j] != pi_e[j] P_e[j, i]")
    return P_e


# cvxpy's form of the matrix-fractional SDP over the n^2 - n pairs: peak 180 MB at n = 9 and
# 4.5 GB at n = 16 (the 3 x 3 and 4 x 4 grids vs the RW evader), past 16 GB at n = 20
SDP_BYTES_PER_N6 = 270


def best_reversible_pursuer(adjacency, P_e, pi_e, pi_p=None, *, method: str = "sdp",
                            solver: str = "CLARABEL", x0=None, tol: float = 1e-10,
                            max_iter: int = 5000, verbose: bool = False) -> ChainResult:
    """The global optimum of Problem 1 over ``π_p``-reversible pursuers (evader reversible).

    Parameters
    ----------
    adjacency : array_like
        Undirected graph (self-loops added).
    P_e, pi_e : array_like
        Reversible evader and its stationary distribution.
    pi_p : array_like, optional
        Pursuer's stationary distribution; default ``pi_e`` (as in the paper).
    method : {"sdp", "mirror"}
        ``"sdp"``: the convex program (below) by cvxpy, exact; its memory grows like
        ``n^6`` and it refuses (``MemoryBudgetError``) before allocating beyond half the
        machine's memory.  ``"mirror"``: entropic mirror descent to the same optimum, for
        larger graphs.
    solver : str
        cvxpy SDP solver for ``"sdp"``.
    x0 : array_like, optional
        Starting pursuer for ``"mirror"`` (``π_p``-reversible; default: the max-entropy chain).
    tol : float
        ``"mirror"`` stops when an accepted step improves ``F`` by less than ``tol · F``.

    Returns
    -------
    ChainResult
        ``objective``: ``mean_meeting_time`` of the returned chain (core evaluator).
    """
    A = as_adjacency(adjacency)
    n = A.shape[0]
    pi_e = check_pi(pi_e, n, "pi_e")
    pi_p = pi_e if pi_p is None else check_pi(pi_p, n, "pi_p")
    P_e = _check_evader(P_e, A, pi_e)
    if method == "sdp":
        import cvxpy as cp

        need = SDP_BYTES_PER_N6 * n**6
        limit = default_memory_limit()
        if need > limit:
            raise MemoryBudgetError(
                f"the SDP of the best reversible pursuer needs about {need / 2**30:.0f} GiB "
                f"for n = {n} (limit {limit / 2**30:.1f} GiB); use method='mirror'")

        _, S_p, F, cons = _reversible_variable(A, pi_p)
        S_e = _symmetrised(P_e, pi_e)
        S_e = (S_e + S_e.T) / 2
        O = np.flatnonzero(~np.eye(n, dtype=bool).ravel(order="F"))
        S_sym = (S_p + S_p.T) / 2
        Kron = cp.kron(S_e, S_sym)
        S_OO = Kron[O][:, O]
        b = np.sqrt(np.kron(pi_e, pi_p))[O]
        Y = np.eye(O.size) - S_OO
        prob = cp.Problem(cp.Minimize(1 + cp.matrix_frac(b, (Y + Y.T) / 2)), cons)
        seconds = _solve(prob, solver, verbose)
        P, res = cleaned_chain(F.value / pi_p[:, None], A, pi_p, reversible=True)
        value = mean_meeting_time(P, P_e, pi_p, pi_e)
        return ChainResult(P, value, float(prob.value), prob.status, "sdp", solver, seconds,
                           prob.solver_stats.num_iters, res)
    if method == "mirror":
        return _mirror(A, P_e, pi_e, pi_p, x0, tol, max_iter)
    raise UnknownMethodError(f"unknown method {method!r}; use 'sdp' or 'mirror'")


def _mirror(A, P_e, pi_e, pi_p, x0, tol, max_iter) -> ChainResult:
    t0 = time.perf_counter()
    if x0 is None:
        from .entropy import max_entropy_chain

        P = max_entropy_chain(A, pi_p).P
    else:
        P = validate_chain(np.asarray(x0, float), A, name="x0")
        if not is_reversible(P, pi_p, tol=1e-9):
            raise MeetingTimeError("x0 must be pi_p-reversible")
    prob = PursuerProblem(A, P_e, pi_e, pi_p)
    pi = pi_p

    def vg(F):
        f, g = prob.value_and_gradient(prob.from_matrix(_rows(F, pi)))
        return f, prob.to_matrix(g) / pi[:, None]

    def val(F):
        return prob.objective(prob.from_matrix(_rows(F, pi)))

    F, f, it, status, _ = entropic_mirror_descent(vg, val, pi[:, None] * P, pi,
                                                  symmetric=True, tol=tol, max_iter=max_iter)
    P, res = cleaned_chain(_rows(F, pi), A, pi_p, reversible=True)
    value = mean_meeting_time(P, P_e, pi_p, pi_e)
    return ChainResult(P, value, float(f), status, "mirror", "sinkhorn",
                       time.perf_counter() - t0, it, res)


def _rows(F, pi):
    P = F / pi[:, None]
    return P / P.sum(1, keepdims=True)
