"""The paper-literal objective: Theorem 1 (iv) written out densely, as a user would
write it from the paper (what the finite-difference peers evaluate)."""

from __future__ import annotations

import numpy as np

from meetingtime import PursuerProblem

BIG = 1e12  # returned where the dense system is singular (some pairs never meet)


def literal_objective(problem: PursuerProblem):
    n = problem.n
    E = np.diag(1.0 - np.eye(n).ravel(order="F"))
    w = np.kron(problem.pi_e, problem.pi_p)
    Pe = problem.P_e
    ones = np.ones(n * n)

    def f(x):
        P = problem.to_matrix(np.asarray(x, float))
        try:
            v = np.linalg.solve(np.eye(n * n) - np.kron(Pe, P) @ E, ones)
        except np.linalg.LinAlgError:
            return BIG
        val = float(w @ v)
        return val if np.isfinite(val) and val > 0 else BIG

    return f
