"""Shared pieces: the result object and the independent check of every returned chain."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import scipy.sparse as sp

from meetingtime import InvalidDistributionError, validate_chain

__all__ = ["ChainResult", "check_pi", "cleaned_chain", "feasibility"]


@dataclass
class ChainResult:
    """A chain returned by a convex program or a fast exact method.

    Attributes
    ----------
    P : ndarray
        The chain, cleaned (entries below 0 clipped, off-graph entries zeroed, rows
        renormalised) and passed through :func:`meetingtime.validate_chain` on the graph.
    objective : float
        The objective recomputed from ``P`` by the core evaluator (never the solver's claim).
    solver_objective : float
        What the solver reported (``nan`` where it reports nothing).
    status : str
        The solver's status string (``"optimal"``, ``"optimal_inaccurate"``, ...).
    method, solver : str
    seconds : float
    iterations : int or None
    residuals : dict
        ``row_sum`` (max |P1 - 1|), ``stationarity`` (max |pi^T P - pi^T|), ``negativity``
        (most negative entry before cleaning), ``off_graph`` (largest entry off the graph
        before cleaning), ``reversibility`` (max |pi_i p_ij - pi_j p_ji|, where relevant).
    """

    P: np.ndarray
    objective: float
    solver_objective: float
    status: str
    method: str
    solver: str
    seconds: float
    iterations: int | None = None
    residuals: dict = field(default_factory=dict)

    def __repr__(self) -> str:  # short, like OptimizeResult's summary
        res = ", ".join(f"{k}={v:.1e}" for k, v in self.residuals.items())
        return (f"ChainResult(method={self.method!r}, solver={self.solver!r}, "
                f"status={self.status!r}, objective={self.objective:.10g}, "
                f"seconds={self.seconds:.3g}, {res})")


def check_pi(pi, n: int, name: str = "pi") -> np.ndarray:
    """A strictly positive probability vector of length ``n`` (``None``: uniform)."""
    if pi is None:
        return np.full(n, 1.0 / n)
    v = np.asarray(pi, dtype=float)
    if v.shape != (n,):
        raise InvalidDistributionError(f"{name} must have {n} entries, got shape {v.shape}")
    if not np.all(np.isfinite(v)) or (v <= 0).any():
        raise InvalidDistributionError(f"{name} must be strictly positive (nodes with zero mass "
                                       "can be removed from the graph)")
    if abs(v.sum() - 1) > 1e-9:
        raise InvalidDistributionError(f"{name} sums to {float(v.sum())!r}, not 1")
    return v


def feasibility(P: np.ndarray, A: np.ndarray, pi: np.ndarray, reversible: bool) -> dict:
    res = {
        "row_sum": float(np.abs(P.sum(1) - 1).max()),
        "stationarity": float(np.abs(pi @ P - pi).max()),
        "negativity": float(max(0.0, -P.min())),
        "off_graph": float(np.abs(P[~A]).max()) if (~A).any() else 0.0,
    }
    if reversible:
        F = pi[:, None] * P
        res["reversibility"] = float(np.abs(F - F.T).max())
    return res


def cleaned_chain(P_raw: np.ndarray, adjacency, pi: np.ndarray, reversible: bool):
    """Residuals of the solver's raw matrix, then a cleaned chain that passes
    :func:`validate_chain` on the graph with ``pi`` stationary to rounding: clip to the
    graph, (symmetrise the flows ``F = Π P`` if reversible), and Sinkhorn-scale ``F`` to
    row and column sums ``pi`` (symmetric scaling keeps reversibility).  Cleaning moves
    entries by the order of the solver's residuals."""

    A = np.asarray(adjacency, dtype=bool)
    P_raw = np.asarray(P_raw, dtype=float)
    res = feasibility(P_raw, A, pi, reversible)
    F = pi[:, None] * np.where(A, np.clip(P_raw, 0.0, None), 0.0)
    if reversible:
        F = (F + F.T) / 2
    F = _sinkhorn(sp.csr_array(F), pi, 1e-15, 10_000)[0].toarray()
    if reversible:
        F = (F + F.T) / 2
    P = F / pi[:, None]
    P = P / P.sum(1, keepdims=True)
    return validate_chain(P, A, tol=1e-8), res


def _sinkhorn(A: sp.csr_array, pi: np.ndarray, tol: float, max_iter: int):
    """Scale ``F = diag(u) A diag(v)`` to row and column sums ``π``; returns (F, iters, err)
    with ``err`` the largest relative row-sum error of ``P = Π^{-1} F`` (the column sums
    are exact after each half-step).

    For a symmetric pattern the symmetric form ``u = v`` (geometric-mean update
    ``x <- sqrt(x π / (A x))``) is used: it keeps ``F`` symmetric (a reversible chain)."""
    symmetric = (A != A.T).nnz == 0
    AT = A.T.tocsr()
    if symmetric:
        x = np.sqrt(pi)
        for it in range(1, max_iter + 1):  # noqa: B007 (the count is returned)
            x = np.sqrt(x * pi / (A @ x))
            err = np.abs(x * (A @ x) / pi - 1).max()
            if err <= tol:
                break
        u = v = x
    else:
        u, v = np.ones_like(pi), np.ones_like(pi)
        for it in range(1, max_iter + 1):  # noqa: B007 (the count is returned)
            u = pi / (A @ v)
            v = pi / (AT @ u)
            err = np.abs(u * (A @ v) / pi - 1).max()
            if err <= tol:
                break
    F = sp.diags_array(u) @ A @ sp.diags_array(v)
    return F, it, float(err)
