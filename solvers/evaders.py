"""The fast evader of the paper (§IV-A) over *all* chains, not only reversible ones.

``min_P K(P)`` subject to ``pi^T P = pi^T``, ``P 1 = 1``, the graph pattern, is Problem 1
with a stationary "evader" (``P_e = I``, ``pi_e = pi_p = pi``): against the identity the
mean meeting time is ``pi^T H pi``, the paper's Kemeny constant (corollary of §III). So the
fast evader is designed by the same SQP, started from the reversible SDP optimum
(``relaxations.min_kemeny_reversible``) and from the multistart points. Where a Hamiltonian
tour exists and ``pi`` is uniform, the tour attains the union bound ``(n + 1)/2`` and is
returned as is (a certified global optimum).
"""

from __future__ import annotations

import numpy as np

from meetingtime import PursuerProblem, kemeny_constant
from meetingtime.graphs import as_adjacency

from .api import design_pursuer

__all__ = ["fast_evader"]


def fast_evader(adjacency, pi=None, *, starts: int = 4, seed: int = 0,
                qp_solver: str = "daqp"):
    """The minimum-Kemeny chain with stationary distribution ``pi`` (uniform by default).

    Returns
    -------
    relaxations.Evader
        ``name`` is ``"fast"``; ``P`` the best chain found, verified feasible.
    """
    from meetingtime.relaxations import Evader, make_evader

    A = as_adjacency(adjacency)
    n = A.shape[0]
    pi = np.full(n, 1.0 / n) if pi is None else np.asarray(pi, float)
    base = make_evader("fast", A, pi)  # the tour (certified) or the reversible SDP optimum
    if np.isclose(kemeny_constant(base.P), (n + 1) / 2, rtol=1e-12) and \
            np.allclose(pi, 1.0 / n):
        return base
    prob = PursuerProblem(A, np.eye(n), pi, pi, name="fast evader (min Kemeny)")
    res = design_pursuer(prob, method="sqp", qp_solver=qp_solver, x0=base.P,
                         starts=starts, seed=seed, tol=1e-9)
    best = base.P
    if res.verification.feasible and res.objective < kemeny_constant(base.P):
        best = res.P
    return Evader("fast", best, pi)
