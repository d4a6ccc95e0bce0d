"""``"dense"``: the paper's Kronecker formula, the reference method.

Forms ``A = I - (P_e ⊗ P_p) E`` (restricted to the finite pairs as in
:mod:`meetingtime.linsolve.base`) as a dense ``n^2 x n^2`` matrix and LU-factors it once
(LAPACK ``getrf``); both the system and its transpose are then solved by ``getrs``.
Memory ``O(n^4)``, time ``O(n^6)``: for small ``n`` and for checking the others.
"""

from __future__ import annotations

import time

import numpy as np
import scipy.linalg as sla
import scipy.sparse as sp

from .base import MeetingSystem, MethodSpec

NAME = "dense"


def memory_bytes(n: int, nnz_p: int, nnz_e: int) -> int:
    return 2 * 8 * n**4 + 64 * n**2


def kronecker_matrix(P_p, P_e, finite: np.ndarray) -> np.ndarray:
    """Dense ``I - 1_U (P_e ⊗ P_p) 1_{O∩U}`` in column-major pair order (index ``i + n j``)."""
    n = P_p.shape[0]
    Pd = P_p.toarray() if sp.issparse(P_p) else np.asarray(P_p)
    Qd = P_e.toarray() if sp.issparse(P_e) else np.asarray(P_e)
    # -(P_e ⊗ P_p): entry (i + n j, k + n l) = -P_e[j, l] P_p[i, k]
    K = (Qd[:, None, :, None] * -Pd[None, :, None, :]).reshape(n * n, n * n)
    u = finite.ravel(order="F")
    if not u.all():
        K[~u, :] = 0.0
    K[:, ~(u & ~np.eye(n, dtype=bool).ravel(order="F"))] = 0.0
    K.flat[:: n * n + 1] += 1.0
    return K


class DenseSystem(MeetingSystem):
    method = NAME

    def __init__(self, P_p, P_e, finite):
        super().__init__(P_p, P_e, finite)
        t = time.perf_counter()
        self._lu = sla.lu_factor(kronecker_matrix(P_p, P_e, self.finite), check_finite=False)
        self.stats.setup_seconds += time.perf_counter() - t

    def _solve(self, C, trans):
        t = time.perf_counter()
        n = self.n
        x = sla.lu_solve(self._lu, np.asarray(C, float).ravel(order="F"), trans=trans)
        self.stats.solve_seconds += time.perf_counter() - t
        return x.reshape((n, n), order="F")

    def solve(self, C, x0=None):
        self.stats.solves += 1
        return self._solve(C, 0)

    def solve_many(self, Cs):
        t = time.perf_counter()
        k, n = len(Cs), self.n
        B = np.asarray(Cs, float).transpose(0, 2, 1).reshape(k, n * n).T  # vec: column-major
        X = sla.lu_solve(self._lu, B)
        self.stats.solves += k
        self.stats.solve_seconds += time.perf_counter() - t
        return X.T.reshape(k, n, n).transpose(0, 2, 1)

    def solve_adjoint(self, C, x0=None):
        self.stats.adjoint_solves += 1
        return self._solve(C, 1)


def factorize(P_p, P_e, finite, **options) -> DenseSystem:
    return DenseSystem(P_p, P_e, finite)


SPEC = MethodSpec(NAME, factorize, memory_bytes, "dense LU of the n^2 x n^2 Kronecker system")
