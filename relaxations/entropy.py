"""The maximum-entropy ("unpredictable") evader (paper §IV-A).

    maximise   H(P) = - Σ_i π_i Σ_j p_ij log p_ij
    subject to π^T P = π^T,  P 1 = 1,  P >= 0 on the edges, 0 elsewhere.

With edge flows ``F_ij = π_i p_ij`` the objective is ``-Σ F log F + Σ F log π_i``... the
KKT conditions give ``F = diag(u) A diag(v)`` with row and column sums ``π``
(NOTES.md): a Sinkhorn–Knopp scaling of the adjacency matrix to the marginals
``(π, π)``.  It exists iff the graph carries a flow with those marginals (a transportation
feasibility problem, decided here by a max-flow computation before iterating).
"""

from __future__ import annotations

import time

import networkx as nx
import numpy as np
import scipy.sparse as sp

from meetingtime import MeetingTimeError, UnknownMethodError
from meetingtime.graphs import as_adjacency

from ._common import ChainResult, _sinkhorn, check_pi, cleaned_chain

__all__ = ["InfeasibleError", "entropy_rate", "max_entropy_chain"]


class InfeasibleError(MeetingTimeError):
    """No chain with the requested stationary distribution exists on the graph."""


def entropy_rate(P, pi) -> float:
    """``H(P) = -Σ_i π_i Σ_j p_ij log p_ij`` (natural log, ``0 log 0 = 0``)."""
    P = np.asarray(P.toarray() if sp.issparse(P) else P, dtype=float)
    with np.errstate(divide="ignore", invalid="ignore"):
        L = np.where(P > 0, P * np.log(np.where(P > 0, P, 1.0)), 0.0)
    return float(-np.asarray(pi) @ L.sum(1))


def _check_flow_feasible(A: np.ndarray, pi: np.ndarray) -> None:
    """Max-flow test: source -> row i (cap π_i) -> column j if A_ij -> sink (cap π_j).

    A flow of value 1 exists iff some nonnegative F on the edges has row and column sums π.
    Raises :class:`InfeasibleError` naming a set of nodes whose outflow capacity is short
    (the min cut) when it does not."""
    n = A.shape[0]
    G = nx.DiGraph()
    for i in range(n):
        G.add_edge("s", ("r", i), capacity=float(pi[i]))
        G.add_edge(("c", i), "t", capacity=float(pi[i]))
    for i, j in zip(*np.nonzero(A), strict=True):
        G.add_edge(("r", int(i)), ("c", int(j)))  # infinite capacity
    value, (S, _) = nx.minimum_cut(G, "s", "t")
    if value < 1 - 1e-9:
        rows = sorted(i for (k, i) in (x for x in S if x != "s") if k == "r")
        nbrs = sorted({int(j) for i in rows for j in np.nonzero(A[i])[0]})
        raise InfeasibleError(
            f"no chain on this graph has the requested stationary distribution: nodes {rows} "
            f"carry mass {pi[rows].sum():.6g} but can only move into nodes {nbrs} of mass "
            f"{pi[nbrs].sum():.6g} (max flow {value:.6g} < 1)"
        )


def max_entropy_chain(adjacency, pi=None, *, method: str = "balancing", solver: str = "CLARABEL",
                      tol: float = 1e-13, max_iter: int = 200_000, self_loops: bool = True,
                      verbose: bool = False) -> ChainResult:
    """The maximum-entropy chain on a graph with stationary distribution ``π``.

    Parameters
    ----------
    adjacency : array_like
        Boolean adjacency (self-loops added).
    pi : array_like, optional
        Strictly positive stationary distribution; default uniform.
    method : {"balancing", "cvxpy"}
        ``"balancing"``: Sinkhorn–Knopp scaling of the adjacency matrix (exact to ``tol``
        in the marginals); ``"cvxpy"``: the convex program with an exponential-cone solver.
    solver : str
        cvxpy solver name for ``method="cvxpy"`` (``CLARABEL``, ``SCS``, ``ECOS``).
    self_loops : bool
        Add the paper's self-loops (default).  With self-loops every ``π`` is feasible
        (``F = diag(π)``); without them some are not.

    Returns
    -------
    ChainResult
        ``objective`` is the entropy rate of the returned chain.

    Raises
    ------
    InfeasibleError
        If no chain on the graph has stationary distribution ``π`` (names the bottleneck).
    """
    A = as_adjacency(adjacency, self_loops=self_loops)
    n = A.shape[0]
    pi = check_pi(pi, n)
    if not np.all(np.diag(A)):  # with every self-loop, F = diag(pi) is a feasible flow
        _check_flow_feasible(A, pi)
    t = time.perf_counter()
    if method == "balancing":
        F, iters, err = _sinkhorn(sp.csr_array(A.astype(float)), pi, tol, max_iter)
        P_raw = (F / pi[:, None]).toarray() if sp.issparse(F) else F / pi[:, None]
        status = "optimal" if err <= tol else f"max_iter (marginal error {err:.1e})"
        solver_name, solver_obj = "sinkhorn", float("nan")
    elif method == "cvxpy":
        import cvxpy as cp

        rows, cols = np.nonzero(A)
        x = cp.Variable(rows.size, nonneg=True)
        Pm = _scatter(x, rows, cols, n)
        cons = [cp.sum(Pm, axis=1) == 1, pi @ Pm == pi]
        obj = cp.Maximize(cp.sum(cp.multiply(pi[rows], cp.entr(x))))
        prob = cp.Problem(obj, cons)
        try:
            prob.solve(solver=solver, verbose=verbose)
        except cp.error.SolverError as exc:
            raise MeetingTimeError(f"cvxpy solver {solver!r} failed: {exc}") from exc
        if x.value is None:
            raise MeetingTimeError(f"cvxpy solver {solver!r} returned status {prob.status}")
        P_raw = np.zeros((n, n))
        P_raw[rows, cols] = x.value
        status, solver_name, solver_obj = prob.status, solver, float(prob.value)
        iters = prob.solver_stats.num_iters
    else:
        raise UnknownMethodError(f"unknown method {method!r}; use 'balancing' or 'cvxpy'")
    seconds = time.perf_counter() - t
    P, res = cleaned_chain(P_raw, A, pi, reversible=False)
    return ChainResult(P, entropy_rate(P, pi), solver_obj, status, method, solver_name, seconds,
                       iters, res)


def _scatter(x, rows, cols, n):
    """The n x n cvxpy expression with ``x`` on the edge positions (a sparse linear map)."""
    S = sp.csr_array((np.ones(rows.size), (rows * n + cols, np.arange(rows.size))),
                     shape=(n * n, rows.size))
    import cvxpy as cp

    return cp.reshape(S @ x, (n, n), order="C")
