"""Shor SDP relaxation of the bilinear program, with RLT products, via cvxpy.

Lift ``v = (1, x, vec M)`` to ``X = v v^T`` relaxed to ``X >= 0`` (PSD), ``X[0, 0] = 1``.
The block ``Z = X[x, M]`` stands for the products ``x_e M_v``; the system becomes linear in
``Z`` (``M[i, j] = 1 + sum_{e=(i,k)} sum_{h != k} P_e[j, h] Z[e, (k, h)]``), and the RLT
products of every linear constraint with every ``M_v`` (row sums, stationarity) and of the
bound factors (``x >= 0``, ``1 - x >= 0``, ``M - 1 >= 0``, ``M_hi - M >= 0``) are added, as
are the Hunter cuts and ``F <= F_ub``. Dimension ``1 + m + n^2``: for the paper's instances
(<= 115) a few seconds; refused above ``max_dim``.
"""

from __future__ import annotations

import numpy as np

from meetingtime import MemoryBudgetError

from ._bilinear import Bilinear, common_cuts
from ._common import BoundResult, Clock, conic_outcome
from .rlt import system_map

NAME = "shor"
REQUIRES = "cvxpy"


def available() -> bool:
    return True


def build(problem, F_ub: float, *, symmetry: bool = True) -> dict:
    """The cvxpy moment matrix ``X ~ [1; x; vec(M)] [1; x; vec(M)]^T`` and its
    constraints: ``X >= 0`` (PSD), the bilinear system on ``Z ~ x vec(M)^T``, the
    equalities times ``M_v`` and ``x_e``, the bound-factor products, Hunter cuts and the
    orbit inequalities."""
    import cvxpy as cp

    n, m = problem.n, problem.m
    N = 1 + m + n * n
    B = Bilinear.of(problem, F_ub)
    X = cp.Variable((N, N), symmetric=True)
    x = X[0, 1:1 + m]
    Mv = X[0, 1 + m:]                      # vec(M), column-major: index k + n h
    Z = X[1:1 + m, 1 + m:]                 # Z[e, v] ~ x_e M_v
    Xx = X[1:1 + m, 1:1 + m]
    # M[i, j] = 1 + sum_e [rows_e = i] sum_{h != k_e} P_e[j, h] Z[e, k_e + n h]
    G = system_map(B)
    A, b = problem.constraints()
    A = A.toarray()
    hi = np.where(np.isfinite(B.M_hi), B.M_hi, 1e9).ravel(order="F")
    lo = B.M_lo.ravel(order="F")
    F = B.W.ravel(order="F") @ Mv
    xcol = cp.reshape(x, (m, 1), order="F") @ np.ones((1, n * n))
    Mrow = np.ones((m, 1)) @ cp.reshape(Mv, (1, n * n), order="F")
    cons = [X >> 0, X[0, 0] == 1, A @ x == b, x >= 0, x <= 1, Mv >= lo, Mv <= hi, F <= F_ub,
            Mv == 1 + G @ cp.vec(Z, order="F"),
            A @ Z == np.outer(b, np.ones(n * n)) @ cp.diag(Mv),   # (A x = b) x M_v
            A @ Xx == np.outer(b, np.ones(m)) @ cp.diag(x),       # (A x = b) x x_e
            Z >= xcol @ np.diag(lo), Z <= xcol @ np.diag(hi),
            Mrow - Z - np.ones((m, 1)) @ lo[None, :] + xcol @ np.diag(lo) >= 0,
            np.ones((m, 1)) @ hi[None, :] - Mrow - xcol @ np.diag(hi) + Z >= 0,
            Xx >= 0]
    extra, orbit = common_cuts(problem, B, x, F, symmetry)
    return {"X": X, "F": F, "constraints": cons + extra, "orbit": orbit, "dimension": N}


def bound(problem, *, P0, F0, time_limit=None, solver: str = "CLARABEL", max_dim: int = 400,
          symmetry=True, **_) -> BoundResult:
    import cvxpy as cp

    clock = Clock()
    n, m = problem.n, problem.m
    N = 1 + m + n * n
    if N > max_dim:
        raise MemoryBudgetError(f"Shor SDP of dimension {N} > max_dim = {max_dim} (n = {n}, "
                                f"m = {m}); use method='rlt'")
    if not np.isfinite(F0):
        return BoundResult(NAME, -np.inf, F0, status="no finite incumbent", P=P0)
    parts = build(problem, F0, symmetry=symmetry)
    prob = cp.Problem(cp.Minimize(parts["F"]), parts["constraints"])
    kw = {"time_limit": float(time_limit)} if time_limit and solver == "CLARABEL" else {}
    prob.solve(solver=solver, **kw)
    lb, status = conic_outcome(prob.status, prob.value, F0, 1e-6)
    return BoundResult(NAME, lb, F0, status=status, seconds=clock(), P=P0,
                       details={"solver": solver, "dimension": N,
                                "orbit": len(parts["orbit"][1])})
