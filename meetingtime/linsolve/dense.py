"""``"dense"``: the paper's Kronecker formula, the reference method.

Forms ``A = I - (P_e ⊗ P_p) E`` (restricted to the finite pairs as in
:mod:`meetingtime.linsolve.base`) as a dense ``n^2 x n^2`` matrix and LU-factors it once
(LAPACK ``getrf``); both the system and its transpose are then solved by ``getrs``.
Memory ``O(n^4)``, time ``O(n^6)``: for small ``n`` and for checking the others.

Accuracy.  LU loses about ``log10(cond)`` digits, and a nearly decomposable pair (blocks
coupled by ``1e-8``) has ``cond ~ 1e8``.  When LAPACK's estimate (``gecon``) puts the
condition number above ``1 / GTH_RCOND`` and both chains are stochastic, the system is
refactored by state reduction: the off-diagonal pairs ``O`` solve
``(I - K_OO) x_O = c_O`` (``K = P_e ⊗ P_p``, and ``x_D = c_D + K_DO x_O`` on the
diagonal), factored as ``L D U`` by elimination without pivoting whose pivots are
``d_t = r_t + Σ_{s>t} W[t, s]``: the probability of meeting next (``r``) plus the
off-diagonal mass to the pairs not yet eliminated, never ``1 - K_tt`` by subtraction
(:mod:`meetingtime.reduction`).  With nonnegative right-hand sides (meeting times, and
the gradient's adjoint) every step adds nonnegative numbers, so each entry is accurate to
rounding whatever the condition number.  The check costs ``O(n^4)`` against the LU's
``O(n^6)``; the refactorisation is an unblocked NumPy loop, several times an LU, paid
only where LU would lose digits.
"""

from __future__ import annotations

import time

import numpy as np
import scipy.linalg as sla
import scipy.sparse as sp

from ..reduction import gth_ldu
from .base import MeetingSystem, MethodSpec

NAME = "dense"
GTH_RCOND = 1e-6  # cond > 1e6: LU would keep fewer than ten digits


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
        K = kronecker_matrix(P_p, P_e, self.finite)
        self._lu = sla.lu_factor(K, check_finite=False)
        self._gth = None
        if _stochastic(P_p) and _stochastic(P_e):
            rcond, _ = sla.lapack.dgecon(self._lu[0], np.linalg.norm(K, 1), norm="1")
            if rcond < GTH_RCOND:
                self._gth = GTHFactors(P_p, P_e, self.finite)
                self.stats.notes.append(f"rcond {rcond:.1e}: state reduction (GTH pivots)")
        self.stats.setup_seconds += time.perf_counter() - t

    def _solve_vec(self, B, trans):
        if self._gth is not None:
            return self._gth.solve(B, trans)
        return sla.lu_solve(self._lu, B, trans=trans)

    def _solve(self, C, trans):
        t = time.perf_counter()
        n = self.n
        x = self._solve_vec(np.asarray(C, float).ravel(order="F"), trans)
        self.stats.solve_seconds += time.perf_counter() - t
        return x.reshape((n, n), order="F")

    def solve(self, C, x0=None):
        self.stats.solves += 1
        return self._solve(C, 0)

    def solve_many(self, Cs):
        t = time.perf_counter()
        k, n = len(Cs), self.n
        B = np.asarray(Cs, float).transpose(0, 2, 1).reshape(k, n * n).T  # vec: column-major
        X = self._solve_vec(B, 0)
        self.stats.solves += k
        self.stats.solve_seconds += time.perf_counter() - t
        return X.T.reshape(k, n, n).transpose(0, 2, 1)

    def solve_adjoint(self, C, x0=None):
        self.stats.adjoint_solves += 1
        return self._solve(C, 1)


def _stochastic(P) -> bool:
    rows = np.asarray(P.sum(axis=1)).ravel()
    return bool(np.abs(rows - 1.0).max() <= 1e-12)


class GTHFactors:
    """``I - K_OO = L D U`` with GTH pivots on the finite off-diagonal pairs ``O`` (module
    docstring); solves the full ``n^2`` system and its transpose."""

    def __init__(self, P_p, P_e, finite: np.ndarray):
        n = P_p.shape[0]
        Pd = P_p.toarray() if sp.issparse(P_p) else np.asarray(P_p)
        Qd = P_e.toarray() if sp.issparse(P_e) else np.asarray(P_e)
        K = np.kron(Qd, Pd)  # (i + n j, k + n l) -> P_e[j, l] P_p[i, k]
        diag = np.eye(n, dtype=bool).ravel(order="F")
        self.O = np.flatnonzero(finite.ravel(order="F") & ~diag)
        self.D = np.flatnonzero(diag)
        self.K_DO = K[np.ix_(self.D, self.O)]
        # the exit mass of a pair: meeting at the next step
        W, d = gth_ldu(K[np.ix_(self.O, self.O)], K[np.ix_(self.O, self.D)].sum(axis=1))
        m = self.O.size
        self.d = d
        self.L = np.eye(m) - np.tril(W, -1) / d[None, :]
        self.U = np.eye(m) - np.triu(W, 1) / d[:, None]
        self.D_finite = finite.ravel(order="F")[self.D]

    def _inner(self, b: np.ndarray, trans: int) -> np.ndarray:
        """``(I - K_OO)^{-1} b`` or its transpose."""
        tri = sla.solve_triangular
        if trans:
            y = tri(self.U, b, trans="T", lower=False, unit_diagonal=True, check_finite=False)
            return tri(self.L, _div(y, self.d), trans="T", lower=True, unit_diagonal=True,
                       check_finite=False)
        y = tri(self.L, b, lower=True, unit_diagonal=True, check_finite=False)
        return tri(self.U, _div(y, self.d), lower=False, unit_diagonal=True,
                   check_finite=False)

    def solve(self, B: np.ndarray, trans: int) -> np.ndarray:
        """The full system ``x = c + 1_U (K x)_{O∩U}`` (``trans=0``) or its transpose."""
        x = np.array(B, dtype=float)
        O, D = self.O, self.D
        if O.size == 0:
            return x
        Dr = D[self.D_finite]
        K_DO = self.K_DO[self.D_finite]
        if trans:
            x[O] = self._inner(x[O] + K_DO.T @ x[Dr], 1)
        else:
            x[O] = self._inner(x[O], 0)
            x[Dr] = x[Dr] + K_DO @ x[O]
        return x


def _div(y: np.ndarray, d: np.ndarray) -> np.ndarray:
    return y / (d if y.ndim == 1 else d[:, None])


def factorize(P_p, P_e, finite, **options) -> DenseSystem:
    return DenseSystem(P_p, P_e, finite)


SPEC = MethodSpec(NAME, factorize, memory_bytes, "dense LU of the n^2 x n^2 Kronecker system")
