"""Hunter's bound on the capture time, minimised over pursuers by a linear program.

Let ``A_t`` be the event that the walkers coincide at step ``t``, started from
``pi_p x pi_e``. Hunter's inequality with the path tree ``A_1 - A_2 - ... - A_t`` gives
``P(T <= t) = P(A_1 u ... u A_t) <= sum_k P(A_k) - sum_k P(A_k n A_{k+1}) = t s - (t-1) q``
with ``s = pi_p^T pi_e`` and, by stationarity,

    q(P_p) = P(A_k n A_{k+1}) = sum_i pi_p(i) pi_e(i) sum_j P_p[i, j] P_e[i, j],

linear in the pursuer. Hence ``F(P_p) >= h(q(P_p))`` with
``h(q) = 1 + sum_{t>=1} (1 - t s + (t-1) q)_+``, increasing in ``q``, and
``min_P F >= h(q_min)``, ``q_min = min q(P)`` over the pursuer polytope (an LP). When the
pursuer cannot avoid moving where the evader may go from a common node (``q_min > 0``, e.g.
the RW evader on a ring with self-loops: ``q = s/3`` for every pursuer) this beats the union
bound; when it can (``q_min = 0``) it equals it.
"""

from __future__ import annotations

import numpy as np
from scipy.optimize import linprog

from ._common import BoundResult, Clock, hunter_bound

NAME = "hunter"
REQUIRES = ""


def available() -> bool:
    return True


def q_coefficients(problem) -> np.ndarray:
    """``c`` with ``q(P) = c^T x`` on the edge variables ``x``."""
    w = problem.pi_p * problem.pi_e
    return w[problem.rows] * problem.P_e[problem.rows, problem.cols]


def bound(problem, *, P0, F0, time_limit=None, **_) -> BoundResult:
    clock = Clock()
    s = float(problem.pi_p @ problem.pi_e)
    c = q_coefficients(problem)
    A, b = problem.constraints()
    lp = linprog(c, A_eq=A, b_eq=b, bounds=(0, 1), method="highs")
    if lp.status != 0:
        return BoundResult(NAME, -np.inf, F0, status=f"lp failed: {lp.message}",
                           seconds=clock(), P=P0)
    q_min = max(0.0, float(lp.fun) - 1e-12)  # rounded down: the bound stays valid
    return BoundResult(NAME, hunter_bound(s, q_min), F0, status="optimal", seconds=clock(),
                       P=P0, details={"s": s, "q_min": q_min})
