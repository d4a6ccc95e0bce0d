"""SciPy baselines: ``SLSQP`` and ``trust-constr``, each with finite-difference gradients
of the paper-literal objective (what a user writes from the paper: ``slsqp-fd``,
``trust-constr-fd``) and with our adjoint gradient and evaluator (the fair peers:
``slsqp``, ``trust-constr``).  ``slsqp-fd-matrix`` is Problem 1 verbatim: the unknown is
the whole matrix ``P_p`` (``n²`` entries, ``p_ij = 0`` off the graph as equality rows,
:func:`solvers._literal.matrix_formulation`).  The same ``2n - 1`` independent row-sum and
stationarity rows as ours.
"""

from __future__ import annotations

import time

import numpy as np
from scipy.optimize import Bounds, LinearConstraint, minimize

from meetingtime import EvalCounters, PursuerProblem

from ._literal import literal_objective, matrix_formulation
from .result import DesignResult, Timer, finish, restore_feasibility

NAMES = ("slsqp", "slsqp-fd", "slsqp-fd-matrix", "trust-constr", "trust-constr-fd")


class _OutOfTime(Exception):
    pass


def solve(problem: PursuerProblem, x0: np.ndarray, *, variant: str = "slsqp",
          tol: float = 1e-8, time_limit: float | None = None, max_iter: int = 5000,
          start: str = "", **_) -> DesignResult:
    timer = Timer()
    problem.reset_warm_starts()  # (a solve depends on its start, not on earlier ones)
    c0 = EvalCounters(**vars(problem.counters))
    matrix = variant.endswith("-matrix")
    fd = "-fd" in variant
    if matrix:  # the unknown is vec(P_p), n² entries
        form = matrix_formulation(problem)
        A, b, nvar = form.A, form.b, form.A.shape[1]
        z0 = form.lift(np.asarray(x0, float))
    else:
        A, b = problem.constraints()
        A, nvar, z0 = A.toarray(), problem.m, np.asarray(x0, float)
    method = "SLSQP" if variant.startswith("slsqp") else "trust-constr"
    best = {"x": z0, "f": np.inf, "nit": 0}
    literal = literal_objective(problem, matrix=matrix) if fd else None
    t_lit = [0.0, 0]

    clock = {"last": timer.elapsed(), "gap": 0.0}

    def check_time():
        # stop where the next evaluation, as far off as the last one was, would come after
        # the limit (SLSQP's own subproblem between two evaluations took ~30 s on the
        # scaling suite's 2,754-variable rgg100 and overran the limit) — as sqp does
        now = timer.elapsed()
        clock["gap"], clock["last"] = now - clock["last"], now
        if time_limit is not None and now + clock["gap"] > time_limit:
            raise _OutOfTime

    def fun(x):
        check_time()
        if fd:
            t = time.perf_counter()
            f = literal(x)
            t_lit[0] += time.perf_counter() - t
            t_lit[1] += 1
            return f
        f, g = problem.value_and_gradient(np.clip(x, 0, None))
        return (f, g) if np.isfinite(f) else (1e12, np.zeros_like(x))

    def track(xk, *args):
        xk = np.asarray(getattr(xk, "x", xk), float)
        best["x"] = xk.copy()
        best["nit"] += 1  # the iterations so far, also when the time limit interrupts

    kw = dict(bounds=Bounds(np.zeros(nvar), np.ones(nvar)), callback=track)
    if method == "SLSQP":
        cons = [{"type": "eq", "fun": lambda x: A @ x - b, "jac": lambda x: A}]
        opts = {"maxiter": max_iter, "ftol": tol * 1e-2}
    else:
        cons = [LinearConstraint(A, b, b)]
        opts = {"maxiter": max_iter, "gtol": tol, "xtol": 1e-14}
    status, message, nit = "max_iter", "", 0
    try:
        with problem.allowing_infeasible():
            res = minimize(fun, best["x"], jac=None if fd else True, method=method,
                           constraints=cons, options=opts, **kw)
        best["x"], nit, message = res.x, int(getattr(res, "nit", 0)), str(res.message)
        status = "converged" if res.success else f"failed: {res.message}"
    except _OutOfTime:
        status, nit = "time_limit", best["nit"]
    extras = {}
    if matrix:  # back to the edges; what the solver left off the graph is reported
        extras["off_graph"] = form.off_graph(best["x"])
        best["x"] = form.drop(best["x"])
    x = restore_feasibility(problem, best["x"])
    out = finish(problem, x, method=variant, status=status, claimed=problem.objective(x),
                 tol=tol, iterations=nit, counters0=c0, timer=timer, start=start,
                 message=message, extras=extras)
    if fd:  # count the literal evaluations as evaluation time
        out.eval_seconds += t_lit[0]
        out.nfev += t_lit[1]
        out.overhead_seconds = max(0.0, out.wall_seconds - out.eval_seconds - out.qp_seconds)
    return out
