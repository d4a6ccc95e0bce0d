"""The deflated Stein operator, inverted through spectral or Schur decompositions.

``G(X) = X - P X Q^T`` (``P = P_p``, ``Q = P_e``) differs from the meeting-time operator
``L(X) = X - P offdiag(X) Q^T`` by ``P Diag(diag X) Q^T``, a rank <= n term, so
``L G^{-1}`` is the identity plus low rank and GMRES on it converges in a few iterations
(NOTES.md, *Preconditioning*).  ``G`` itself is singular wherever an eigenvalue product
``λ_a(P) μ_b(Q) = 1`` (always at ``λ = μ = 1``; several times for periodic pairs).  We
*deflate them all*: in the decomposed coordinates each vanishing factor ``1 - λ_a μ_b``
is replaced by 1, which for ``λ = μ = 1`` is exactly the paper-notes' deflation
``+ (π_p^T X π_e) 1 1^T``.  Any nonsingular replacement keeps GMRES exact; it only
affects the iteration count.

Three ways to apply ``G^{-1}``, tried in this order:

* ``"symmetric"``: both chains reversible with positive stationary ``π``; then
  ``Π^{1/2} P Π^{-1/2}`` is symmetric and ``eigh`` gives a perfectly conditioned basis.
* ``"eig"``: a general eigendecomposition ``P = V Λ V^{-1}``, accepted when it
  reconstructs ``P`` to 1e-9 (so not for defective or badly non-normal chains).
* ``"schur"``: complex Schur forms ``P = U T U^*`` and a column-by-column triangular
  Stein solve (Bartels–Stewart style), robust for any pair but BLAS-2 bound.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.linalg as sla
import scipy.sparse as sp

from ..chains import chain_structure, is_reversible, stationary_distributions

__all__ = ["SpectralBasis", "SteinPreconditioner", "spectral_basis"]

UNIT_TOL = 1e-8
EIG_RECON_TOL = 1e-9


def _dense(P) -> np.ndarray:
    return P.toarray() if sp.issparse(P) else np.asarray(P, dtype=float)


def _symmetric_basis(P: np.ndarray):
    """``(λ, V, V^{-1})`` from ``Π^{1/2} P Π^{-1/2} = U Λ U^T`` if ``P`` is reversible with a
    positive stationary distribution, else ``None``."""
    if np.abs(P.sum(1) - 1).max() > 1e-12 or (P < 0).any():
        return None
    support = P > 0
    if (support != support.T).any():  # π_i p_ij = π_j p_ji with π > 0: a symmetric support
        return None
    st = chain_structure(P)
    if not st.irreducible:
        return None
    pi = stationary_distributions(P).pi
    if pi.min() <= 1e-12 * pi.max() or not is_reversible(P, pi, tol=1e-12):
        return None
    r = np.sqrt(pi)
    S = (r[:, None] * P) / r[None, :]
    lam, U = np.linalg.eigh((S + S.T) / 2)
    return lam, U / r[:, None], U.T * r[None, :]


def _eig_basis(P: np.ndarray):
    lam, V = np.linalg.eig(P)
    try:
        Vinv = np.linalg.inv(V)
    except np.linalg.LinAlgError:
        return None
    recon = np.linalg.norm((V * lam) @ Vinv - P) / max(np.linalg.norm(P), 1e-300)
    if not np.isfinite(recon) or recon > EIG_RECON_TOL:
        return None
    return lam, V, Vinv


@dataclass(frozen=True)
class SpectralBasis:
    """``P = V diag(lam) V^{-1}``; ``kind`` is ``"symmetric"`` or ``"eig"``."""

    kind: str
    lam: np.ndarray
    V: np.ndarray
    Vinv: np.ndarray


def spectral_basis(P, kind: str = "auto") -> SpectralBasis | None:
    """The reversible (symmetric) eigenbasis of ``P`` if it has one, else a general
    eigenbasis that reconstructs ``P`` to 1e-9, else ``None`` (use Schur forms).
    Computed once per chain and reusable (the evader's is fixed during pursuer design)."""
    P = _dense(P)
    if kind in ("auto", "symmetric"):
        b = _symmetric_basis(P)
        if b is not None:
            return SpectralBasis("symmetric", *b)
    if kind in ("auto", "eig"):
        b = _eig_basis(P)
        if b is not None:
            return SpectralBasis("eig", *b)
    return None


class SteinPreconditioner:
    """Apply ``G^{-1}`` (and ``G``, and the adjoints) of the deflated Stein operator.

    Parameters
    ----------
    P_p, P_e : array_like or sparse
        Pursuer and evader chains.
    kind : {"auto", "symmetric", "eig", "schur"}
        Decomposition to use; ``"auto"`` tries them in that order.
    basis_p, basis_e : SpectralBasis, optional
        Precomputed bases (:func:`spectral_basis`), e.g. the evader's, fixed across many
        pursuers.
    unit_tol : float
        Eigenvalue products with ``|1 - λ μ| < unit_tol`` are deflated (larger for chains
        whose rows are off by rounding: their unit eigenvalue is off by as much).
    """

    def __init__(self, P_p, P_e, kind: str = "auto", basis_p=None, basis_e=None,
                 unit_tol: float = UNIT_TOL):
        P, Q = _dense(P_p), _dense(P_e)
        bp = bq = None
        if kind != "schur":
            bp = basis_p if basis_p is not None else spectral_basis(P, kind)
            bq = basis_e if basis_e is not None else spectral_basis(Q, kind)
        if bp is not None and bq is not None:
            self.kind = "symmetric" if bp.kind == bq.kind == "symmetric" else "eig"
            lam, self.V, self.Vinv = bp.lam, bp.V, bp.Vinv
            mu, self.W, self.Winv = bq.lam, bq.V, bq.Vinv
            R = 1.0 - np.outer(lam, mu)
            unit = np.abs(R) < unit_tol
            R[unit] = 1.0
            self.R = R
            # λ_a μ_b / R_ab: V^{-1} G~^{-1}(P Diag(d) Q^T) W^{-T} = (V^{-1} Diag(d) W^{-T}) ⊙ Rt
            self.Rt = np.outer(lam, mu) / R
            self.n_deflated = int(unit.sum())
            self._real = not (np.iscomplexobj(self.V) or np.iscomplexobj(self.W))
        else:
            self.kind = "schur"
            self.T, self.Up = sla.schur(P.astype(complex), output="complex")
            self.S, self.Uq = sla.schur(Q.astype(complex), output="complex")
            t, s = np.diag(self.T), np.diag(self.S)
            fac = 1.0 - np.outer(t, s)  # fac[i, j] = 1 - T_ii S_jj
            self.F = (np.abs(fac) < unit_tol).astype(float)
            self.n_deflated = int(self.F.sum())

    # --- the low-rank terms of the meeting-time operator, in spectral coordinates -------
    def inverse_of_sandwich_diag(self, d: np.ndarray) -> np.ndarray:
        """``G~^{-1}(P Diag(d) Q^T) = V [(V^{-1} Diag(d) W^{-T}) ⊙ Rt] W^T`` (uses
        ``V^{-1} P = Λ V^{-1}``), three products instead of four plus two sparse ones."""
        return self._out(self.V @ (((self.Vinv * d) @ self.Winv.T) * self.Rt) @ self.W.T)

    def diag_inverse_of_sandwich_diag(self, d: np.ndarray) -> np.ndarray:
        """``diag G~^{-1}(P Diag(d) Q^T)``: two products."""
        Z = ((self.Vinv * d) @ self.Winv.T) * self.Rt
        return self._out(np.einsum("ib,ib->i", self.V @ Z, self.W))

    def adjoint_inverse_of_diag(self, e: np.ndarray) -> np.ndarray:
        """``G~^{-*}(Diag(e)) = V^{-T} [(V^T Diag(e) W) / R] W^{-1}``."""
        return self._out(self.Vinv.T @ (((self.V.T * e) @ self.W) / self.R) @ self.Winv)

    def diag_sandwich_of_adjoint_inverse_of_diag(self, e: np.ndarray) -> np.ndarray:
        """``diag(P^T G~^{-*}(Diag(e)) Q) = diag(V^{-T} [(V^T Diag(e) W) ⊙ Rt] W^{-1})``."""
        Z = ((self.V.T * e) @ self.W) * self.Rt
        return self._out(np.einsum("ib,bi->i", self.Vinv.T @ Z, self.Winv))

    # --- spectral coordinates ----------------------------------------------------------
    def _out(self, Y):
        return Y if self._real else Y.real

    def inverse(self, C: np.ndarray) -> np.ndarray:
        """``G^{-1}(C)``: ``V [(V^{-1} C W^{-T}) / (1 - λ μ^T)] W^T``."""
        if self.kind == "schur":
            return self._schur_inverse(C)
        return self._out(self.V @ ((self.Vinv @ C @ self.Winv.T) / self.R) @ self.W.T)

    def inverse_adjoint(self, C: np.ndarray) -> np.ndarray:
        """``G^{-*}(C)``: ``V^{-T} [(V^T C W) / (1 - λ μ^T)] W^{-1}``."""
        if self.kind == "schur":
            return self._schur_inverse_adjoint(C)
        return self._out(self.Vinv.T @ ((self.V.T @ C @ self.W) / self.R) @ self.Winv)

    def forward(self, X: np.ndarray) -> np.ndarray:
        """``G(X)`` (the exact inverse of :meth:`inverse`), for warm starts."""
        if self.kind == "schur":
            Y = self.Up.conj().T @ X @ self.Uq.conj()
            Y = Y - self.T @ Y @ self.S.T + self.F * Y
            return (self.Up @ Y @ self.Uq.T).real
        return self._out(self.V @ ((self.Vinv @ X @ self.Winv.T) * self.R) @ self.W.T)

    def forward_adjoint(self, X: np.ndarray) -> np.ndarray:
        """``G*(X)``."""
        if self.kind == "schur":
            Z = self.Up.T @ X @ self.Uq
            Z = Z - self.T.T @ Z @ self.S + self.F * Z
            return (self.Up.conj() @ Z @ self.Uq.conj().T).real
        return self._out(self.Vinv.T @ ((self.V.T @ X @ self.W) * self.R) @ self.Winv)

    # --- Schur coordinates: Y - T Y S^T + F ⊙ Y = C', T and S upper triangular ---------
    def _schur_inverse(self, C):
        T, S, n = self.T, self.S, self.T.shape[0]
        Cp = self.Up.conj().T @ C @ self.Uq.conj()
        Y = np.zeros_like(Cp)
        for j in range(n - 1, -1, -1):
            rhs = Cp[:, j] + T @ (Y[:, j + 1 :] @ S[j, j + 1 :])
            A = -S[j, j] * T
            A[np.diag_indices(n)] += 1.0 + self.F[:, j]
            Y[:, j] = sla.solve_triangular(A, rhs, lower=False, check_finite=False)
        return (self.Up @ Y @ self.Uq.T).real

    def _schur_inverse_adjoint(self, C):
        T, S, n = self.T, self.S, self.T.shape[0]
        Rp = self.Up.T @ C @ self.Uq
        Z = np.zeros_like(Rp)
        TT = T.T
        for j in range(n):
            rhs = Rp[:, j] + TT @ (Z[:, :j] @ S[:j, j])
            A = -S[j, j] * TT
            A[np.diag_indices(n)] += 1.0 + self.F[:, j]
            Z[:, j] = sla.solve_triangular(A, rhs, lower=True, check_finite=False)
        return (self.Up.conj() @ Z @ self.Uq.conj().T).real
