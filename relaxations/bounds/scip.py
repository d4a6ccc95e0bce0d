"""Global solve of the bilinear program by SCIP (spatial branch and bound, pyscipopt).

Variables ``x`` (edges, in ``[0, 1]``), ``M`` (``1 <= M <= M_hi``, valid bounds from the
incumbent) and ``Y = (M - diag M) P_e^T`` as explicit variables with their own bounds; the
``n^2`` bilinear equations ``M[i, j] = 1 + sum_{e=(i,k)} x_e Y[k, j]``; and, to make it much
better than the plain formulation:

- the linear RLT/Kac identities ``sum_i pi_p(i) M[i, j] = 1 + sum_k pi_p(k) Y[k, j]``
  (exact consequences of stationarity, see :mod:`._bilinear`);
- the Hunter cuts ``F >= a_tau + b_tau q(x)`` (the union bound is the ``q = 0`` case) and
  the objective cutoff ``F <= F_ub``;
- symmetry breaking: ``x_{e0} >= x_e`` over the orbit of ``e0`` under the automorphisms of
  (graph, ``P_e``, ``pi_p``, ``pi_e``) — dihedral on rings, the symmetric group on complete
  graphs against the RW evader;
- the incumbent (e.g. the SQP optimum) given to SCIP as a starting solution.

Returns SCIP's proven dual bound as the lower bound, and its best solution (re-verified by
the core) if it beats the incumbent.
"""

from __future__ import annotations

import numpy as np

from meetingtime import progress

from ._bilinear import Bilinear, symmetry_orbit
from ._common import BoundResult, Clock

NAME = "scip"
REQUIRES = "pyscipopt (pip install pyscipopt)"


def available() -> bool:
    try:
        import pyscipopt  # noqa: F401
    except ImportError:
        return False
    return True


def _watch(mdl) -> None:
    """Report SCIP's dual bound, incumbent and gap as it solves (at most twice a second)
    to the progress listener (:mod:`meetingtime.progress`)."""
    import time

    from pyscipopt import SCIP_EVENTTYPE, Eventhdlr

    events = SCIP_EVENTTYPE.NODESOLVED | SCIP_EVENTTYPE.LPSOLVED | SCIP_EVENTTYPE.BESTSOLFOUND

    class Watch(Eventhdlr):
        last = 0.0

        def eventinit(self):
            self.model.catchEvent(events, self)

        def eventexit(self):
            self.model.dropEvent(events, self)

        def eventexec(self, event):
            now = time.perf_counter()
            if now - self.last >= 0.5:
                self.last = now
                m = self.model
                progress.report("bound", dual=m.getDualbound(), primal=m.getPrimalbound(),
                                gap=m.getGap(), nodes=m.getNNodes())

    mdl.includeEventhdlr(Watch(), "meetingtime_progress", "reports the dual bound and gap")


def bound(problem, *, P0, F0, time_limit=None, gap: float = 1e-4, symmetry: bool = True,
          hunter: bool = True, rlt: bool = True, verbose: bool = False, threads: int = 1,
          formulation: str = "rlt", obbt_time: float | None = None, **_) -> BoundResult:
    clock = Clock()
    if not np.isfinite(F0):
        return BoundResult(NAME, -np.inf, F0, status="no finite incumbent", P=P0)
    cutoff = F0 * (1 + 1e-6)  # keeps the incumbent strictly feasible for SCIP
    # bound tightening on M by the RLT LP first (default: a fifth of the time, <= 120 s)
    if obbt_time is None:
        obbt_time = min(120.0, 0.2 * (time_limit or 600.0))
    ob_info: dict = {}
    M_lo = M_hi = None
    if obbt_time > 0 and problem.m * problem.n ** 2 <= 100_000:
        from .rlt import RLT, obbt

        ob = obbt(RLT(problem, cutoff, symmetry=symmetry), rounds=50, time_budget=obbt_time)
        if ob["infeasible"]:
            return BoundResult(NAME, F0, F0, status="optimal (bound tightening: nothing "
                               "beats the incumbent)", seconds=clock(), P=P0,
                               details={"obbt_history": ob["history"]})
        n_ = problem.n
        M_lo = ob["lo"].reshape((n_, n_), order="F")
        M_hi = ob["hi"].reshape((n_, n_), order="F")
        ob_info = {"obbt_lb": float(ob["history"][-1]), "obbt_rounds": len(ob["history"]) - 1,
                   "obbt_seconds": clock()}
    B = Bilinear.of(problem, cutoff, M_lo, M_hi)
    mdl, v = _model(B, formulation, verbose)
    orbit = _cuts(mdl, v, B, problem, cutoff, rlt=rlt, hunter=hunter, symmetry=symmetry)
    if time_limit is not None:
        mdl.setParam("limits/time", max(1.0, float(time_limit) - clock()))
    for xe in v["x"]:  # branch on the pursuer's probabilities first: M follows from them
        mdl.chgVarBranchPriority(xe, 10)
    mdl.setParam("limits/gap", float(gap))
    mdl.setParam("parallel/maxnthreads", int(threads))
    # the incumbent as a starting solution, moved by an automorphism into the
    # symmetry-broken region (same objective)
    P0m = np.asarray(P0, float)
    if orbit[0] >= 0:
        P0m = _into_orbit_region(problem, P0m, *orbit)
    _start(mdl, v, B, P0m)
    if progress.active():
        _watch(mdl)
    mdl.optimize()
    return _result(mdl, v, B, problem, P0m, F0, clock, {**ob_info, "orbit": len(orbit[1])})


def _model(B, formulation: str, verbose: bool):
    """SCIP's model of Problem 1 as a bilinear program: edge variables ``x``, meeting times
    ``M`` and ``Y = M~ P_e^T`` (bounded by ``B``), the polytope, and ``M = 1 1^T + P Y``
    (``formulation="plain"``: bilinear rows; ``"rlt"``: products ``Z = x_e M_v`` with the
    system linear in ``Z`` and every polytope row times every ``M_v``, so that SCIP's root
    LP is the RLT bound).  Returns the model and its variables."""
    from pyscipopt import Model, quicksum

    n, m, r, c = B.n, B.m, B.rows, B.cols
    mdl = Model("meeting-time pursuer")
    if not verbose:
        mdl.hideOutput()
    x = [mdl.addVar(lb=0.0, ub=1.0, name=f"x{e}") for e in range(m)]
    M = [[mdl.addVar(lb=float(B.M_lo[i, j]), ub=float(B.M_hi[i, j]), name=f"M{i}_{j}")
          for j in range(n)] for i in range(n)]
    Y = [[mdl.addVar(lb=float(B.Y_lo[k, j]), ub=float(B.Y_hi[k, j]), name=f"Y{k}_{j}")
          for j in range(n)] for k in range(n)]
    for k in range(n):
        for j in range(n):
            mdl.addCons(Y[k][j] == quicksum(float(B.P_e[j, h]) * M[k][h] for h in range(n)
                                            if h != k and B.P_e[j, h] != 0))
    out_edges = [[e for e in range(m) if r[e] == i] for i in range(n)]
    for i in range(n):
        mdl.addCons(quicksum(x[e] for e in out_edges[i]) == 1)
    for k in range(n - 1):
        mdl.addCons(quicksum(float(B.pi_p[r[e]]) * x[e] for e in range(m) if c[e] == k)
                    == float(B.pi_p[k]))
    Z = None
    if formulation == "plain":
        for i in range(n):
            for j in range(n):
                mdl.addCons(M[i][j] == 1 + quicksum(x[e] * Y[c[e]][j] for e in out_edges[i]))
    else:
        Z = _rlt_products(mdl, B, x, M, out_edges)
    return mdl, {"x": x, "M": M, "Y": Y, "Z": Z}


def _rlt_products(mdl, B, x, M, out_edges):
    """The products ``Z[e][v] = x_e M_v``, the meeting-time system linear in them, and the
    RLT rows (module docstring)."""
    from pyscipopt import quicksum

    n, m, r, c = B.n, B.m, B.rows, B.cols
    Z = [[None] * (n * n) for _ in range(m)]
    for e in range(m):
        for kk in range(n):
            for h in range(n):
                z = mdl.addVar(lb=0.0, ub=float(B.M_hi[kk, h]), name=f"Z{e}_{kk + n * h}")
                mdl.addCons(z == x[e] * M[kk][h])
                Z[e][kk + n * h] = z
    for i in range(n):
        for j in range(n):
            mdl.addCons(M[i][j] == 1 + quicksum(
                float(B.P_e[j, h]) * Z[e][c[e] + n * h] for e in out_edges[i]
                for h in range(n) if h != c[e] and B.P_e[j, h] != 0))
    for v in range(n * n):
        kk, h = v % n, v // n
        for i in range(n):
            mdl.addCons(quicksum(Z[e][v] for e in out_edges[i]) == M[kk][h])
        for k in range(n - 1):
            mdl.addCons(quicksum(float(B.pi_p[r[e]]) * Z[e][v] for e in range(m)
                                 if c[e] == k) == float(B.pi_p[k]) * M[kk][h])
    return Z


def _cuts(mdl, v, B, problem, cutoff: float, *, rlt: bool, hunter: bool, symmetry: bool):
    """The objective ``F <= cutoff`` as a variable to minimise, the Kac rows (``rlt``),
    Hunter's cuts and symmetry breaking on an orbit of edges; returns the orbit."""
    from pyscipopt import quicksum

    n, m = B.n, B.m
    x, M, Y = v["x"], v["M"], v["Y"]
    F = quicksum(float(B.W[i, j]) * M[i][j] for i in range(n) for j in range(n))
    mdl.addCons(F <= cutoff)
    if rlt:
        for j in range(n):
            mdl.addCons(quicksum(float(B.pi_p[i]) * M[i][j] for i in range(n))
                        == 1 + quicksum(float(B.pi_p[k]) * Y[k][j] for k in range(n)))
    if hunter:
        q = quicksum(float(B.q_coef[e]) * x[e] for e in range(m) if B.q_coef[e] != 0)
        for a, bq in B.hunter_cuts():
            mdl.addCons(F >= a + bq * q)
    orbit = (-1, [])
    if symmetry:
        e0, orb = orbit = symmetry_orbit(problem)
        for e in orb:
            mdl.addCons(x[e0] >= x[e])
    z = mdl.addVar(lb=None, name="F")
    mdl.addCons(z == F)
    mdl.setObjective(z, "minimize")
    v["F"] = z
    return orbit


def _start(mdl, v, B, P0m) -> None:
    """The incumbent as SCIP's starting solution (checked by SCIP when solving starts)."""
    import meetingtime as mt

    n, m, r, c = B.n, B.m, B.rows, B.cols
    M0 = mt.solve_meeting_times(P0m, B.P_e, "dense" if n <= 10 else "auto").M
    if not np.all(np.isfinite(M0)):
        return
    sol = mdl.createSol()
    x0 = P0m[r, c]
    for e in range(m):
        mdl.setSolVal(sol, v["x"][e], float(x0[e]))
    Y0 = (M0 * (1 - np.eye(n))) @ B.P_e.T
    for i in range(n):
        for j in range(n):
            mdl.setSolVal(sol, v["M"][i][j], float(M0[i, j]))
            mdl.setSolVal(sol, v["Y"][i][j], float(Y0[i, j]))
    mdl.setSolVal(sol, v["F"], float(np.sum(B.W * M0)))
    if v["Z"] is not None:
        M0v = M0.ravel(order="F")
        for e in range(m):
            for k in range(n * n):
                mdl.setSolVal(sol, v["Z"][e][k], float(x0[e] * M0v[k]))
    mdl.addSol(sol, free=True)


def _result(mdl, v, B, problem, P0m, F0: float, clock, details: dict) -> BoundResult:
    """SCIP's dual bound and its best chain, verified by the core (a SCIP solution within
    its own feasibility tolerance may fail our 1e-8 check: the incumbent is kept then,
    and ``finish`` takes the better verified one)."""
    from ._common import _verified

    n, r, c = B.n, B.rows, B.cols
    lb = float(mdl.getDualbound())
    P_best = P0m
    if mdl.getNSols() > 0:
        best = mdl.getBestSol()
        xs = np.array([mdl.getSolVal(best, xe) for xe in v["x"]])
        cand = np.zeros((n, n))
        cand[r, c] = np.clip(xs, 0, None)
        cand /= cand.sum(1, keepdims=True)
        P_best = cand
    res = BoundResult(NAME, min(lb, F0) if np.isfinite(lb) else -np.inf, F0,
                      status=mdl.getStatus(), seconds=clock(), P=P_best,
                      details={**details, "nodes": mdl.getNNodes(),
                               "scip_primal": float(mdl.getPrimalbound()),
                               "scip_gap": float(mdl.getGap())})
    if _verified(problem, P_best) > F0:
        res.P = P0m
    return res


def _into_orbit_region(problem, P, e0: int, orbit: list[int]) -> np.ndarray:
    """``sigma P sigma^T`` for an automorphism ``sigma`` with ``x_{e0} >= x_e`` on the orbit."""
    from ._common import automorphisms

    r, c = problem.rows, problem.cols
    for s in automorphisms(problem):
        Q = np.empty_like(P)
        Q[np.ix_(s, s)] = P  # (sigma P)[sigma(i), sigma(k)] = P[i, k]
        x = Q[r, c]
        if all(x[e0] >= x[e] - 1e-12 for e in orbit):
            return Q
    return P
