"""Level-1 RLT linear relaxation of the bilinear program, via cvxpy (HiGHS).

Product variables ``Z[e, v] ~ x_e M_v`` for every edge ``e`` and every pair ``v`` (``m n^2``
of them). Then, all linear:

- the system ``M[i, j] = 1 + sum_{e=(i,k)} sum_{h != k} P_e[j, h] Z[e, (k, h)]``;
- RLT products of every equality of the polytope with every ``M_v``: row sums
  ``sum_{e=(i,.)} Z[e, v] = M_v`` and stationarity ``sum_i pi_p(i) Z[(i,k), v] = pi_p(k) M_v``
  (their aggregate is the Kac identity);
- McCormick bound factors ``(x)(M - 1)``, ``(x)(M_hi - M)``, ``(1 - x)(M - 1)``,
  ``(1 - x)(M_hi - M)`` ``>= 0``;
- Hunter cuts, ``F <= F_ub``, symmetry breaking.

Sharing ``Z`` between all ``j`` is what the cheap :mod:`.mccormick` relaxation lacks: against
the complete graph's RW evader (``P_e = 1 1^T / n``) this LP alone proves ``F = n`` for every
pursuer (the paper's lemma), because the lemma's proof uses only these linear identities.
"""

from __future__ import annotations

import numpy as np
import scipy.sparse as sp

from meetingtime import MemoryBudgetError

from ._bilinear import Bilinear, common_cuts
from ._common import BoundResult, Clock

NAME = "rlt"
REQUIRES = "cvxpy"


def available() -> bool:
    return True


def system_map(B: Bilinear) -> sp.csr_array:
    """``G`` with ``vec(M) - 1 = G vec(Z)`` (``Z`` m x n^2, both column-major)."""
    n, m = B.n, B.m
    Gi, Gj, Gv = [], [], []
    for e in range(m):
        k = B.cols[e]
        for j in range(n):
            for h in range(n):
                if h != k and B.P_e[j, h] != 0:
                    Gi.append(B.rows[e] + n * j)
                    Gj.append(e + m * (k + n * h))
                    Gv.append(B.P_e[j, h])
    return sp.csr_array((Gv, (Gi, Gj)), shape=(n * n, m * n * n))


class RLT:
    """The level-1 RLT LP of one problem. The bounds on ``M`` enter as constants (cvxpy
    parameters multiplying variables would make the canonicalisation quadratic in the
    number of products); :meth:`set_bounds` rebuilds, the objective ``c`` is a parameter."""

    def __init__(self, problem, F_ub: float, *, symmetry: bool = True, M_lo=None,
                 M_hi=None):
        import cvxpy as cp

        self.problem_, self.F_ub, self.symmetry = problem, F_ub, symmetry
        self.B = B = Bilinear.of(problem, F_ub, M_lo, M_hi)
        self.n, self.m = B.n, B.m
        self.c = cp.Parameter(self.n * self.n)
        self._G = system_map(B)
        self.set_bounds(B.M_lo.ravel(order="F"),
                        np.where(np.isfinite(B.M_hi), B.M_hi, 1e9).ravel(order="F"))

    def set_bounds(self, lo: np.ndarray, hi: np.ndarray) -> None:
        import cvxpy as cp

        self.lo, self.hi = np.asarray(lo, float), np.asarray(hi, float)
        B, m, N = self.B, self.m, self.n * self.n
        x = cp.Variable(m)
        Mv = cp.Variable(N)              # vec(M), column-major
        Z = cp.Variable((m, N))
        A, b = self.problem_.constraints()
        F = B.W.ravel(order="F") @ Mv
        X = cp.reshape(x, (m, 1), order="F") @ np.ones((1, N))
        Mrow = np.ones((m, 1)) @ cp.reshape(Mv, (1, N), order="F")
        LO, HI = np.ones((m, 1)) @ self.lo[None, :], np.ones((m, 1)) @ self.hi[None, :]
        cons = [A @ x == b, x >= 0, x <= 1, Mv >= self.lo, Mv <= self.hi, F <= self.F_ub,
                Mv == 1 + self._G @ cp.vec(Z, order="F"),
                A @ Z == cp.reshape(b, (A.shape[0], 1), order="F") @ cp.reshape(
                    Mv, (1, N), order="F"),
                Z >= cp.multiply(LO, X), Z <= cp.multiply(HI, X),
                Mrow - Z - LO + cp.multiply(LO, X) >= 0,
                HI - Mrow - cp.multiply(HI, X) + Z >= 0]
        extra, self.orbit = common_cuts(self.problem_, B, x, F, self.symmetry)
        self.F, self.Mv, self.x = F, Mv, x
        self.problem = cp.Problem(cp.Minimize(self.c @ Mv), cons + extra)

    def solve(self, c: np.ndarray, solver: str | None = None, time_limit=None):
        """``min c^T vec(M)``; returns the value (``inf`` if infeasible, ``nan`` else)."""
        import cvxpy as cp

        from .mccormick import _solve

        self.c.value = c
        try:
            self.solver = _solve(self.problem, solver, time_limit)
        except cp.error.SolverError:  # a failed LP tightens nothing; the bounds stay valid
            return np.nan
        st = self.problem.status
        if st in ("infeasible", "infeasible_inaccurate"):
            return np.inf
        return float(self.problem.value) if st in ("optimal", "optimal_inaccurate") \
            else np.nan

    def lower_bound(self, **kw) -> float:
        v = self.solve(self.B.W.ravel(order="F"), **kw)
        return -np.inf if np.isnan(v) else v


def obbt(rlt: RLT, *, rounds: int = 20, time_budget: float = 60.0, rtol: float = 1e-3,
         clock=None) -> dict:
    """Optimisation-based bound tightening of ``M``: ``min`` and ``max`` of each ``M_v``
    over the RLT polytope (with ``F <= F_ub``), then the envelopes rebuilt with the new
    bounds, repeated until the bound on ``F`` stops moving (``rtol``), ``rounds`` or the
    time budget. Every tightened bound is valid for every pursuer with ``F <= F_ub``
    (rounded outwards by 1e-7 relative for the LP tolerance). Returns the bounds and the
    history of the lower bound on ``F``."""
    import time

    t0 = time.perf_counter()
    N = rlt.n * rlt.n
    lo, hi = rlt.lo.copy(), rlt.hi.copy()
    hist = [rlt.lower_bound()]
    for _ in range(rounds):
        if not np.isfinite(hist[-1]):
            break
        for v in range(N):
            if time.perf_counter() - t0 > time_budget:
                break
            e = np.zeros(N)
            e[v] = 1.0
            up = -rlt.solve(-e)
            if np.isfinite(up):
                hi[v] = min(hi[v], up * (1 + 1e-7) + 1e-9)
            down = rlt.solve(e)
            if np.isfinite(down):
                lo[v] = max(lo[v], down * (1 - 1e-7) - 1e-9)
            if lo[v] > hi[v] or (np.isinf(up) and up < 0):  # nothing with F <= F_ub
                hist.append(np.inf)
                return {"lo": lo, "hi": hi, "history": hist, "infeasible": True}
        rlt.set_bounds(lo, hi)
        hist.append(rlt.lower_bound())
        if time.perf_counter() - t0 > time_budget or not np.isfinite(hist[-1]) or \
                hist[-1] - hist[-2] <= rtol * abs(hist[-1]):
            break
    return {"lo": lo, "hi": hi, "history": hist, "infeasible": hist[-1] == np.inf}


def bound(problem, *, P0, F0, time_limit=None, solver: str | None = None,
          max_products: int = 400_000, symmetry=True, obbt_rounds: int = 0,
          **_) -> BoundResult:
    """The RLT bound; with ``obbt_rounds > 0`` after bound tightening (within the time
    limit, default 60 s)."""
    clock = Clock()
    n, m = problem.n, problem.m
    if m * n * n > max_products:
        raise MemoryBudgetError(f"RLT needs m n^2 = {m * n * n:,} product variables "
                                f"(> max_products = {max_products:,}); use 'mccormick'")
    if not np.isfinite(F0):
        return BoundResult(NAME, -np.inf, F0, status="no finite incumbent", P=P0)
    lp = RLT(problem, F0, symmetry=symmetry)
    details = {"products": m * n * n, "orbit": len(lp.orbit[1])}
    if obbt_rounds:
        # the budget is what is left of the limit after building and the first solve
        ob = obbt(lp, rounds=obbt_rounds,
                  time_budget=max(0.0, (time_limit or 60.0) * 0.9 - clock()))
        details.update(obbt_rounds=len(ob["history"]) - 1, obbt_history=ob["history"])
        value = ob["history"][-1]
    else:
        value = lp.lower_bound(solver=solver, time_limit=time_limit)
    st = lp.problem.status
    if not np.isfinite(value) and value > 0:
        lb, status = F0, "infeasible: nothing beats the incumbent"
    elif np.isfinite(value):
        lb, status = value * (1 - 1e-7), st
    else:
        lb, status = -np.inf, st
    details["solver"] = getattr(lp, "solver", "")
    return BoundResult(NAME, lb, F0, status=status, seconds=clock(), P=P0, details=details)
