"""``"sparse"``: a sparse direct solve on the finite off-diagonal pairs.

The off-diagonal unknowns satisfy ``(I - K_OO) x_O = c_O`` with ``K = P_e ⊗ P_p``
(sparse, ``nnz(P_p) nnz(P_e)`` entries); the diagonal follows as
``x_D = c_D + K_DO x_O``.  For the adjoint, ``λ_D = c_D`` and
``(I - K_OO)^T λ_O = c_O + K_DO^T λ_D``.  One SuperLU factorisation (COLAMD ordering)
serves both.  Fill grows like that of a 4-D mesh, so this is for moderate ``n``.
"""

from __future__ import annotations

import time

import numpy as np
import scipy.sparse as sp
import scipy.sparse.linalg as spla

from .base import MeetingSystem, MethodSpec

NAME = "sparse"


def memory_bytes(n: int, nnz_p: int, nnz_e: int) -> int:
    # the Kronecker matrix plus an LU whose fill we bound by 30x (seen on grids up to n=100)
    return 12 * nnz_p * nnz_e * 32 + 64 * n**2


class SparseSystem(MeetingSystem):
    method = NAME

    def __init__(self, P_p, P_e, finite):
        super().__init__(P_p, P_e, finite)
        t = time.perf_counter()
        n = self.n
        K = sp.kron(sp.csr_array(P_e), sp.csr_array(P_p), format="csr")
        u = self.finite.ravel(order="F")
        diag = np.eye(n, dtype=bool).ravel(order="F")
        self._O = np.flatnonzero(u & ~diag)
        self._D = np.flatnonzero(u & diag)
        K_rows_O = K[self._O]
        self._K_OO = K_rows_O[:, self._O]
        self._K_DO = K[self._D][:, self._O]
        A = sp.eye_array(self._O.size, format="csc") - self._K_OO.tocsc()
        self._lu = spla.splu(A.tocsc()) if self._O.size else None
        self.stats.setup_seconds += time.perf_counter() - t

    def solve(self, C, x0=None):
        t = time.perf_counter()
        self.stats.solves += 1
        c = np.asarray(C, float).ravel(order="F")
        x = c.copy()
        if self._lu is not None:
            xO = self._lu.solve(c[self._O])
            x[self._O] = xO
            x[self._D] = c[self._D] + self._K_DO @ xO
        self.stats.solve_seconds += time.perf_counter() - t
        return x.reshape((self.n, self.n), order="F")

    def solve_many(self, Cs):
        t = time.perf_counter()
        k, n = len(Cs), self.n
        c = np.asarray(Cs, float).transpose(0, 2, 1).reshape(k, n * n).T
        x = c.copy()
        if self._lu is not None:
            xO = self._lu.solve(np.ascontiguousarray(c[self._O]))
            x[self._O] = xO
            x[self._D] = c[self._D] + self._K_DO @ xO
        self.stats.solves += k
        self.stats.solve_seconds += time.perf_counter() - t
        return x.T.reshape(k, n, n).transpose(0, 2, 1)

    def solve_adjoint(self, C, x0=None):
        t = time.perf_counter()
        self.stats.adjoint_solves += 1
        c = np.asarray(C, float).ravel(order="F")
        x = c.copy()
        if self._lu is not None:
            rhs = c[self._O] + self._K_DO.T @ c[self._D]
            x[self._O] = self._lu.solve(rhs, trans="T")
        self.stats.solve_seconds += time.perf_counter() - t
        return x.reshape((self.n, self.n), order="F")


def factorize(P_p, P_e, finite, **options) -> SparseSystem:
    return SparseSystem(P_p, P_e, finite)


SPEC = MethodSpec(NAME, factorize, memory_bytes, "SuperLU of the off-diagonal Kronecker system")
