"""The linear system behind every meeting-time computation, shared by all methods.

Theorem 1 (iv) of the paper: ``vec(M) = (I - (P_e ⊗ P_p) E)^{-1} 1``, equivalently the
matrix equation (NOTES.md, operator form)

    L(X) = X - P_p offdiag(X) P_e^T = C,        C = 1 1^T for the meeting times,

with adjoint ``L*(Λ) = Λ - offdiag(P_p^T Λ P_e)`` (used by gradients).  Pairs whose
meeting time is infinite are taken out: on them the equation is replaced by ``X = C``
(they are never reached from a finite pair, so the rest of the system is unchanged).
Writing U for the finite pairs and O∩U for the finite off-diagonal pairs,

    L_U(X)  = X - 1_U ⊙ (P_p (1_{O∩U} ⊙ X) P_e^T),
    L_U*(Λ) = Λ - 1_{O∩U} ⊙ (P_p^T (1_U ⊙ Λ) P_e).

A method module provides ``factorize(P_p, P_e, finite, **options) -> MeetingSystem``;
the system solves both equations, reusing what it factored.
"""

from __future__ import annotations

import os
from abc import ABC, abstractmethod
from dataclasses import dataclass, field

import numpy as np
import scipy.sparse as sp

__all__ = ["MeetingSystem", "MethodSpec", "SolveStats", "default_memory_limit"]


def default_memory_limit() -> int:
    """Half of the machine's physical memory, in bytes."""
    try:
        return os.sysconf("SC_PHYS_PAGES") * os.sysconf("SC_PAGE_SIZE") // 2
    except (ValueError, OSError, AttributeError):  # non-POSIX
        return 8 * 2**30


@dataclass
class SolveStats:
    """What the last solves cost: counts, iterations and seconds (cumulative)."""

    solves: int = 0
    adjoint_solves: int = 0
    iterations: int = 0
    setup_seconds: float = 0.0
    solve_seconds: float = 0.0
    notes: list[str] = field(default_factory=list)


@dataclass(frozen=True)
class MethodSpec:
    """A registered linear-solve method.

    Attributes
    ----------
    name : str
    factorize : callable
        ``factorize(P_p, P_e, finite, **options) -> MeetingSystem``.
    memory_bytes : callable
        ``memory_bytes(n, nnz_p, nnz_e) -> int``: an upper estimate of the peak memory.
    summary : str
    options : frozenset of str
        The keyword options ``factorize`` takes.
    """

    name: str
    factorize: object
    memory_bytes: object
    summary: str
    options: frozenset = frozenset()


class MeetingSystem(ABC):
    """``L_U`` and ``L_U*`` for one pair of chains, ready to solve with any right-hand side."""

    method: str = "?"

    def __init__(self, P_p, P_e, finite: np.ndarray):
        self.n = P_p.shape[0]
        self.P_p = P_p
        self.P_e = P_e
        self.finite = np.asarray(finite, dtype=bool)
        self.finite_off = self.finite.copy()
        np.fill_diagonal(self.finite_off, False)
        self.all_finite = bool(self.finite.all())
        self.stats = SolveStats()

    # --- the operators, matrix-free (two products with P_p and P_e) ---------------------
    def apply(self, X: np.ndarray) -> np.ndarray:
        """``L_U(X)``."""
        Y = _sandwich(self.P_p, np.where(self.finite_off, X, 0.0), self.P_e)
        return X - np.where(self.finite, Y, 0.0)

    def apply_adjoint(self, L: np.ndarray) -> np.ndarray:
        """``L_U*(Λ)``."""
        Y = _sandwich_t(self.P_p, np.where(self.finite, L, 0.0), self.P_e)
        return L - np.where(self.finite_off, Y, 0.0)

    @abstractmethod
    def solve(self, C: np.ndarray, x0: np.ndarray | None = None) -> np.ndarray:
        """Solve ``L_U(X) = C``; ``x0`` is a warm start where the method uses one."""

    @abstractmethod
    def solve_adjoint(self, C: np.ndarray, x0: np.ndarray | None = None) -> np.ndarray:
        """Solve ``L_U*(Λ) = C``."""

    def solve_many(self, Cs: np.ndarray) -> np.ndarray:
        """Solve ``L_U(X_k) = C_k`` for a stack ``Cs`` of shape ``(k, n, n)``.  Methods
        override this to share work across right-hand sides (exact Hessians need ``m``)."""
        return np.stack([self.solve(C) for C in Cs])

    def residual(self, X: np.ndarray, C: np.ndarray) -> float:
        """Relative residual ``||L_U(X) - C||_F / ||X||_F``."""
        return float(np.linalg.norm(self.apply(X) - C) / max(np.linalg.norm(X), 1e-300))


def _sandwich(P, X, Q):
    """``P X Q^T`` for dense or sparse ``P``, ``Q`` and dense ``X``."""
    Y = P @ X
    return (Q @ Y.T).T if sp.issparse(Q) else Y @ Q.T


def _sandwich_t(P, X, Q):
    """``P^T X Q``."""
    Y = P.T @ X
    return (Q.T @ Y.T).T if sp.issparse(Q) else Y @ Q
