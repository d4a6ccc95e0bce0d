r"""The paper-literal peers' model: Theorem 1 (iv) written out densely, as a user would
write it from the paper (what the finite-difference and symbolic peers evaluate).

Two formulations of Problem 1:

* on the edge variables (``problem.m`` unknowns, as ours): a user who noticed that the
  off-graph entries are fixed at zero;
* verbatim (:func:`matrix_formulation`): the unknown is the whole ``n x n`` matrix ``P_p``
  (``vec`` column-major, ``n²`` unknowns) with the paper's constraint list —
  ``P_p 1 = 1``, ``π_p^T P_p = π_p^T``, ``p_ij >= 0`` on the edges and ``p_ij = 0`` off
  them (equality rows).  As for every method, the dependent stationarity row is left out.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from meetingtime import PursuerProblem

BIG = 1e12  # returned where the dense system is singular (some pairs never meet)


def literal_objective(problem: PursuerProblem, matrix: bool = False):
    r"""``F = (π_e ⊗ π_p)^T (I - (P_e ⊗ P_p) E)^{-1} 1`` (Theorem 1 (iv)), one dense solve
    of order ``n²``; its argument is the edge vector, or ``vec(P_p)`` if ``matrix``."""
    n = problem.n
    E = np.diag(1.0 - np.eye(n).ravel(order="F"))
    w = np.kron(problem.pi_e, problem.pi_p)
    Pe = problem.P_e
    ones = np.ones(n * n)

    def f(x):
        x = np.asarray(x, float)
        P = x.reshape(n, n, order="F") if matrix else problem.to_matrix(x)
        try:
            v = np.linalg.solve(np.eye(n * n) - np.kron(Pe, P) @ E, ones)
        except np.linalg.LinAlgError:
            return BIG
        val = float(w @ v)
        return val if np.isfinite(val) and val > 0 else BIG

    return f


@dataclass(frozen=True)
class MatrixFormulation:
    """Problem 1 over ``z = vec(P_p)`` (column-major): ``A z = b``, ``0 <= z <= 1``."""

    A: np.ndarray
    b: np.ndarray
    edge_index: np.ndarray  # z[edge_index] is the edge vector x

    def lift(self, x: np.ndarray) -> np.ndarray:
        z = np.zeros(self.A.shape[1])
        z[self.edge_index] = x
        return z

    def drop(self, z: np.ndarray) -> np.ndarray:
        return np.asarray(z, float)[self.edge_index].copy()

    def off_graph(self, z: np.ndarray) -> float:
        """Largest off-graph entry of ``z`` (the residual of the ``p_ij = 0`` rows)."""
        mask = np.ones(self.A.shape[1], dtype=bool)
        mask[self.edge_index] = False
        return float(np.abs(np.asarray(z)[mask]).max()) if mask.any() else 0.0


def matrix_formulation(problem: PursuerProblem) -> MatrixFormulation:
    """The paper's constraint list over all ``n²`` entries: ``n`` row sums, ``n - 1``
    stationarity rows (the dependent one out), one row ``p_ij = 0`` per non-edge."""
    n, pi = problem.n, problem.pi_p
    idx = np.arange(n * n).reshape(n, n, order="F")  # idx[i, j] = i + n j
    rows = []
    for i in range(n):
        r = np.zeros(n * n)
        r[idx[i, :]] = 1.0
        rows.append(r)
    for j in range(n - 1):
        r = np.zeros(n * n)
        r[idx[:, j]] = pi
        rows.append(r)
    off = np.argwhere(~problem.adjacency)
    Z = np.zeros((len(off), n * n))
    Z[np.arange(len(off)), idx[off[:, 0], off[:, 1]]] = 1.0
    A = np.vstack([np.array(rows), Z])
    b = np.concatenate([np.ones(n), pi[: n - 1], np.zeros(len(off))])
    return MatrixFormulation(A, b, idx[problem.rows, problem.cols])
