"""``mirror``: entropic mirror descent on the pursuer's edge flows (our second method).

The general (non-reversible) version of :func:`relaxations.mirror.entropic_mirror_descent`:
flows ``F = Π_p P_p`` with row and column sums ``π_p``, each step a closed-form Sinkhorn
balancing of ``F ⊙ exp(-η ∇_F)`` — a sequential convex (KL-proximal) method.  It cannot set
entries exactly to zero, so it converges slowly where the optimum is on the boundary
(tours); it is here to be compared, and as a robust warm start.
"""

from __future__ import annotations

import numpy as np
import scipy.sparse as sp
from meetingtime.relaxations.mirror import entropic_mirror_descent

from meetingtime import EvalCounters, PursuerProblem

from .result import DesignResult, Timer, finish, restore_feasibility

NAME = "mirror"


def _feasible(problem: PursuerProblem, x: np.ndarray) -> np.ndarray:
    """Flows whose support admits no balancing with row and column sums ``π_p``, not even
    in the limit (:func:`meetingtime.problem.balance_flows` then keeps a stationarity
    error): return the Euclidean projection onto the polytope ``{A x = b, x >= 0}``
    instead (a QP, ``H = I``), then clean it up."""
    y = restore_feasibility(problem, x, iters=2000)
    if max(problem.feasibility(y).values()) <= 1e-12:
        return y
    from .qp import available_backends, solve_qp

    A, b = problem.constraints()
    backend = next(q for q in ("daqp", "proxqp", "osqp") if q in available_backends())
    res = solve_qp(sp.eye(problem.m, format="csc"), -x, A, b, np.zeros(problem.m),
                   np.ones(problem.m), backend, eps_abs=1e-12)
    return restore_feasibility(problem, res.x) if res.found else y


def solve(problem: PursuerProblem, x0: np.ndarray, *, tol: float = 1e-8,
          time_limit: float | None = None, max_iter: int = 5000, start: str = "",
          **_) -> DesignResult:
    timer = Timer()
    problem.reset_warm_starts()  # (a solve depends on its start, not on earlier ones)
    c0 = EvalCounters(**vars(problem.counters))
    pi = problem.pi_p

    def chain(F):
        P = F / pi[:, None]
        return problem.from_matrix(P / P.sum(1, keepdims=True))

    def vg(F):
        f, g = problem.value_and_gradient(chain(F))
        return f, problem.to_matrix(g) / pi[:, None]

    F0 = pi[:, None] * problem.to_matrix(np.maximum(x0, 1e-12) * (x0 > 0) + 1e-12 * (x0 <= 0))
    F, f, it, status, hist = entropic_mirror_descent(
        vg, lambda F: problem.objective(chain(F)), F0, pi, symmetric=False,
        tol=tol * 1e-2, max_iter=max_iter, time_limit=time_limit)
    x = _feasible(problem, chain(F))
    kkt = problem.kkt_residual(x)
    status = "converged" if kkt <= tol else ("stalled" if status == "converged" else status)
    return finish(problem, x, method=NAME, status=status, claimed=f, tol=tol, iterations=it,
                  counters0=c0, timer=timer, start=start, history=hist)
