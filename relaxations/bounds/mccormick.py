"""McCormick relaxation of the bilinear program (:mod:`._bilinear`), via cvxpy: the cheap
one (``m n`` product variables; :mod:`.rlt` lifts ``m n^2``).

Variables ``x`` (edges), ``M`` and ``Wx[e, j]`` standing for ``x_e Y[k_e, j]``:

- ``M = 1 + S Wx`` (the bilinear system, linearised);
- McCormick envelopes of ``Wx = x Y`` on ``x in [0, 1]``, ``Y in [Y_lo, Y_hi]``;
- RLT products of the stationarity equations with ``Y``: ``T Wx = diag(pi_p) Y``;
- Hunter cuts ``F >= a_tau + b_tau q(x)``, the valid bounds ``1 <= M <= M_hi`` from the
  incumbent's ``F_ub`` (with ``F <= F_ub``), and the symmetry-breaking orbit inequalities.

A lower bound on ``min F``; if the LP is infeasible no pursuer beats the incumbent and the
bound is ``F_ub`` itself.
"""

from __future__ import annotations

import numpy as np

from ._bilinear import Bilinear, common_cuts
from ._common import BoundResult, Clock, conic_outcome

NAME = "mccormick"
REQUIRES = "cvxpy"


def available() -> bool:
    return True


def build(problem, F_ub: float, *, symmetry: bool = True, hunter: bool = True):
    """The cvxpy variables and constraints (shared with :mod:`.shor`)."""
    import cvxpy as cp

    B = Bilinear.of(problem, F_ub)
    n, m = B.n, B.m
    x = cp.Variable(m, nonneg=True)
    M = cp.Variable((n, n))
    Wx = cp.Variable((m, n))
    A, b = problem.constraints()
    Moff = M - cp.diag(cp.diag(M))
    Y = Moff @ B.P_e.T
    Ye = B.col_selector() @ Y
    S, T = B.row_incidence(), B.stationarity_weights()
    ylo, yhi = B.col_selector() @ B.Y_lo, B.col_selector() @ B.Y_hi
    yhi = np.where(np.isfinite(yhi), yhi, 1e9)
    X = cp.reshape(x, (m, 1), order="F") @ np.ones((1, n))
    F = cp.sum(cp.multiply(B.W, M))
    hi = np.where(np.isfinite(B.M_hi), B.M_hi, 1e9)
    cons = [A @ x == b, x <= 1, M >= B.M_lo, M <= hi, F <= F_ub,
            M == 1 + S @ Wx,
            Wx >= cp.multiply(ylo, X), Wx >= Ye + cp.multiply(yhi, X) - yhi,
            Wx <= cp.multiply(yhi, X), Wx <= Ye + cp.multiply(ylo, X) - ylo,
            T @ Wx == cp.multiply(B.pi_p[:, None] * np.ones((1, n)), Y)]
    extra, orbit = common_cuts(problem, B, x, F, symmetry, hunter)
    cons += extra
    return {"x": x, "M": M, "F": F, "constraints": cons, "bilinear": B, "orbit": orbit}


def _solve(prob, solver: str | None, time_limit):
    import cvxpy as cp

    solver = solver or ("HIGHS" if "HIGHS" in cp.installed_solvers() else "CLARABEL")
    kw = {}
    if time_limit is not None and solver == "HIGHS":
        kw["time_limit"] = float(time_limit)
    prob.solve(solver=solver, **kw)
    return solver


def bound(problem, *, P0, F0, time_limit=None, solver: str | None = None, symmetry=True,
          **_) -> BoundResult:
    import cvxpy as cp

    clock = Clock()
    if not np.isfinite(F0):
        return BoundResult(NAME, -np.inf, F0, status="no finite incumbent", P=P0)
    parts = build(problem, F0, symmetry=symmetry)
    prob = cp.Problem(cp.Minimize(parts["F"]), parts["constraints"])
    solver = _solve(prob, solver, time_limit)
    lb, status = conic_outcome(prob.status, prob.value, F0, 1e-7)
    return BoundResult(NAME, lb, F0, status=status, seconds=clock(), P=P0,
                       details={"solver": solver,
                                "variables": prob.size_metrics.num_scalar_variables,
                                "orbit": len(parts["orbit"][1])})
