"""The bilinear form of Problem 1 shared by the relaxations and the global solve.

With ``Y[k, j] = sum_{h != k} P_e[j, h] M[k, h]`` (linear in ``M``), Theorem 1's system
``M = 1 1^T + P_p (M - diag M) P_e^T`` reads, edge by edge (``e = (i, k)``, ``x_e = P_p[i, k]``),

    M[i, j] = 1 + sum_{e = (i, k)} x_e Y[k, j]                     (bilinear: x times M)

and multiplying the stationarity equations ``sum_i pi_p(i) x_{(i,k)} = pi_p(k)`` by
``Y[k, j]`` (an RLT product, exact at every feasible point) gives the *linear* identities

    sum_i pi_p(i) M[i, j] = 1 + sum_k pi_p(k) Y[k, j]              (for every j)

whose ``pi_e``-average is the Kac identity ``sum_i pi_p(i) pi_e(i) M[i, i] = 1``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp

from ._common import automorphisms, m_bounds

__all__ = ["Bilinear", "common_cuts", "symmetry_orbit"]


@dataclass
class Bilinear:
    """Index maps and valid bounds of the bilinear program of one problem."""

    n: int
    m: int
    rows: np.ndarray
    cols: np.ndarray
    P_e: np.ndarray
    pi_p: np.ndarray
    pi_e: np.ndarray
    W: np.ndarray          # objective weights pi_p(i) pi_e(j)
    M_lo: np.ndarray
    M_hi: np.ndarray
    Y_lo: np.ndarray
    Y_hi: np.ndarray
    s: float
    q_coef: np.ndarray     # q(P) = q_coef @ x (Hunter)

    @classmethod
    def of(cls, problem, F_ub: float, M_lo=None, M_hi=None) -> Bilinear:
        """``M_lo``/``M_hi`` override the a-priori bounds (e.g. after :func:`.rlt.obbt`)."""
        n = problem.n
        lo, hi = m_bounds(problem, F_ub)
        if M_lo is not None:
            lo = np.maximum(lo, M_lo)
        if M_hi is not None:
            hi = np.minimum(hi, M_hi)
        off = 1.0 - np.eye(n)
        Pe = problem.P_e
        Y_lo = (lo * off) @ Pe.T
        with np.errstate(invalid="ignore"):
            Y_hi = np.where(np.isfinite(hi), hi, 0.0) * off @ Pe.T
        Y_hi = np.where(((~np.isfinite(hi)) * off) @ (Pe.T > 0) > 0, np.inf, Y_hi)
        from .hunter import q_coefficients

        q = q_coefficients(problem)
        return cls(n, problem.m, problem.rows, problem.cols, Pe, problem.pi_p, problem.pi_e,
                   np.outer(problem.pi_p, problem.pi_e), lo, hi, Y_lo, Y_hi,
                   float(problem.pi_p @ problem.pi_e), q)

    def row_incidence(self) -> sp.csr_array:
        """``S`` (n x m): ``S[i, e] = 1`` for ``e = (i, k)``."""
        return sp.csr_array((np.ones(self.m), (self.rows, np.arange(self.m))),
                            shape=(self.n, self.m))

    def col_selector(self) -> sp.csr_array:
        """``C`` (m x n): ``(C Y)[e] = Y[k_e]``."""
        return sp.csr_array((np.ones(self.m), (np.arange(self.m), self.cols)),
                            shape=(self.m, self.n))

    def stationarity_weights(self) -> sp.csr_array:
        """``T`` (n x m): ``T[k, e] = pi_p(i)`` for ``e = (i, k)``."""
        return sp.csr_array((self.pi_p[self.rows], (self.cols, np.arange(self.m))),
                            shape=(self.n, self.m))

    def hunter_cuts(self) -> list[tuple[float, float]]:
        """``(a_tau, b_tau)``: ``F >= a_tau + b_tau q`` (partial sums of Hunter's bound,
        each valid because ``(v)_+ >= v``) for every ``tau`` at which a term
        ``1 - t s + (t - 1) q`` can still be positive: ``q <= q_hi = sum_i w_i max_k
        P_e[i, k]`` gives ``tau <= (1 - q_hi) / (s - q_hi)`` (capped at ``50 / s``)."""
        w = self.pi_p * self.pi_e
        q_hi = float(w @ self.P_e.max(axis=1))
        cap = 50.0 / self.s
        tau = cap if q_hi >= self.s * (1 - 1e-12) else min(cap, (1 - q_hi) / (self.s - q_hi))
        cuts, a, b = [], 1.0, 0.0
        for t in range(1, int(np.ceil(tau)) + 1):
            a += 1.0 - t * self.s
            b += t - 1
            cuts.append((a, b))
        return cuts


def symmetry_orbit(problem) -> tuple[int, list[int]]:
    """An edge variable ``e0`` and the other edges of its orbit under the instance's
    automorphisms: ``x_{e0} >= x_e`` for every ``e`` of the orbit is valid (some optimal
    pursuer, mapped by an automorphism, puts the orbit's largest probability on ``e0``).
    Returns ``(-1, [])`` when the instance has no symmetry."""
    auts = automorphisms(problem)
    if len(auts) <= 1:
        return -1, []
    index = {(int(i), int(k)): e for e, (i, k) in enumerate(zip(problem.rows, problem.cols,
                                                               strict=True))}
    best = (-1, [])
    for e0, (i, k) in enumerate(zip(problem.rows, problem.cols, strict=True)):
        if i == k:
            continue
        orbit = {index[(int(s[i]), int(s[k]))] for s in auts} - {e0}
        if len(orbit) > len(best[1]):
            best = (e0, sorted(orbit))
    return best


def common_cuts(problem, B: Bilinear, x, F, symmetry: bool = True, hunter: bool = True):
    """The cvxpy constraints every relaxation adds: Hunter cuts ``F >= a + b q(x)`` and the
    orbit inequalities of :func:`symmetry_orbit`. Returns ``(constraints, orbit)``."""
    cons = []
    if hunter:
        q = B.q_coef @ x
        cons += [F >= a + bq * q for a, bq in B.hunter_cuts()]
    orbit = (-1, [])
    if symmetry:
        e0, orb = orbit = symmetry_orbit(problem)
        cons += [x[e0] >= x[e] for e in orb]
    return cons, orbit
