"""Kemeny-constant SDPs over reversible chains, and the fastest-mixing chain.

For a chain reversible with respect to ``π > 0``, ``S = Π^{1/2} P Π^{-1/2}`` is symmetric
and affine in ``P``.  With ``q = sqrt(π)``, ``Y = (I - S + q q^T)^{-1}`` has eigenvalues
``1`` and ``1/(1 - λ_k)``, so the paper's Kemeny constant is ``K = tr(Y)`` (Patel,
Agharkar, Bullo), a convex function of ``P`` (``tr`` of the inverse of an affine map).

Weighted case (a stationary evader with distribution ``π_e`` against a ``π_p``-reversible
pursuer, corollary of §III): ``Σ_i π_p[i] H_ij = Z_jj / π_p[j]`` and ``Z_jj = Y_jj``, so

    F = Σ_j (π_e[j] / π_p[j]) Y_jj = tr(W Y),     W = diag(π_e / π_p),

still convex (``matrix_frac(W^{1/2}, I - S + q q^T)``).  ``π_e = π_p`` gives ``K``.
"""

from __future__ import annotations

import time

import numpy as np

from meetingtime import MeetingTimeError, kemeny_constant, mean_meeting_time
from meetingtime.graphs import as_adjacency

from ._common import ChainResult, check_pi, cleaned_chain

__all__ = ["SDP_SOLVERS", "fastest_mixing_chain", "min_kemeny_reversible", "slem"]

SDP_SOLVERS = ("CLARABEL", "SCS", "CVXOPT")


def _reversible_variable(A: np.ndarray, pi: np.ndarray):
    """cvxpy expressions: ``P`` on the edges, its constraints (stochastic, reversible,
    hence π-stationary), and the symmetric ``S = Π^{1/2} P Π^{-1/2}``."""
    import cvxpy as cp

    n = A.shape[0]
    iu, ju = np.nonzero(np.triu(A))
    # symmetric flows F_ij = π_i p_ij = F_ji on the undirected edges (i <= j)
    f = cp.Variable(iu.size, nonneg=True)
    import scipy.sparse as sp

    rows = np.concatenate([iu, ju[iu != ju]])
    cols = np.concatenate([ju, iu[iu != ju]])
    idx = np.concatenate([np.arange(iu.size), np.flatnonzero(iu != ju)])
    Smap = sp.csr_array((np.ones(rows.size), (rows * n + cols, idx)), shape=(n * n, iu.size))
    F = cp.reshape(Smap @ f, (n, n), order="C")
    r = np.sqrt(pi)
    S = cp.multiply(np.outer(1 / r, 1 / r), F)  # Π^{-1/2} F Π^{-1/2} = Π^{1/2} P Π^{-1/2}
    P = cp.multiply((1 / pi)[:, None] @ np.ones((1, n)), F)
    cons = [cp.sum(F, axis=1) == pi]
    return P, S, F, cons


def _solve(prob, solver: str, verbose: bool):
    import cvxpy as cp

    if solver not in cp.installed_solvers():
        raise MeetingTimeError(f"cvxpy solver {solver!r} is not installed "
                               f"(installed: {cp.installed_solvers()})")
    t = time.perf_counter()
    try:
        prob.solve(solver=solver, verbose=verbose)
    except cp.error.SolverError as exc:
        raise MeetingTimeError(f"cvxpy solver {solver!r} failed: {exc}") from exc
    if prob.status not in ("optimal", "optimal_inaccurate"):
        raise MeetingTimeError(f"cvxpy solver {solver!r} returned status {prob.status!r}")
    return time.perf_counter() - t


def min_kemeny_reversible(adjacency, pi=None, weights=None, *, solver: str = "CLARABEL",
                          verbose: bool = False) -> ChainResult:
    """Minimal (weighted) Kemeny constant over ``π``-reversible chains on the graph.

    Parameters
    ----------
    adjacency : array_like
        Undirected graph (self-loops added).
    pi : array_like, optional
        Stationary distribution of the chain (``π_p``), strictly positive; default uniform.
    weights : array_like, optional
        The stationary evader's distribution ``π_e``; the objective is then the mean meeting
        time ``π_p^T H π_e`` against it.  Default ``π`` (the Kemeny constant).
    solver : {"CLARABEL", "SCS", "CVXOPT"}

    Returns
    -------
    ChainResult
        ``objective``: the mean meeting time against the stationary evader recomputed by
        :func:`meetingtime.mean_meeting_time` (equal to :func:`kemeny_constant` when
        ``weights`` is ``None``).
    """
    import cvxpy as cp

    A = as_adjacency(adjacency)
    n = A.shape[0]
    pi = check_pi(pi, n)
    pi_e = pi if weights is None else check_pi(weights, n, "weights")
    _, S, F, cons = _reversible_variable(A, pi)
    q = np.sqrt(pi)
    X = np.eye(n) - S + np.outer(q, q)
    Wh = np.diag(np.sqrt(pi_e / pi))
    obj = cp.matrix_frac(Wh, (X + X.T) / 2)
    prob = cp.Problem(cp.Minimize(obj), cons)
    seconds = _solve(prob, solver, verbose)
    P, res = cleaned_chain(F.value / pi[:, None], A, pi, reversible=True)
    value = (kemeny_constant(P, pi) if weights is None
             else mean_meeting_time(P, np.eye(n), pi, pi_e))
    return ChainResult(P, value, float(prob.value), prob.status, "sdp", solver, seconds,
                       prob.solver_stats.num_iters, res)


def slem(P, pi) -> float:
    """Second-largest eigenvalue modulus of a ``π``-reversible chain: ``||S - q q^T||_2``."""
    r = np.sqrt(pi)
    S = (r[:, None] * P) / r[None, :]
    ev = np.linalg.eigvalsh((S + S.T) / 2 - np.outer(r, r))
    return float(np.abs(ev).max())


def fastest_mixing_chain(adjacency, pi=None, *, solver: str = "CLARABEL",
                         verbose: bool = False) -> ChainResult:
    """Fastest-mixing reversible chain (Boyd, Diaconis, Xiao): minimise the second-largest
    eigenvalue modulus ``||Π^{1/2} P Π^{-1/2} - q q^T||_2`` over ``π``-reversible chains on
    the graph, an SDP.  ``objective`` is the SLEM recomputed from the returned chain."""
    import cvxpy as cp

    A = as_adjacency(adjacency)
    n = A.shape[0]
    pi = check_pi(pi, n)
    _, S, F, cons = _reversible_variable(A, pi)
    q = np.sqrt(pi)
    obj = cp.sigma_max((S + S.T) / 2 - np.outer(q, q))
    prob = cp.Problem(cp.Minimize(obj), cons)
    seconds = _solve(prob, solver, verbose)
    P, res = cleaned_chain(F.value / pi[:, None], A, pi, reversible=True)
    return ChainResult(P, slem(P, pi), float(prob.value), prob.status, "sdp", solver, seconds,
                       prob.solver_stats.num_iters, res)
