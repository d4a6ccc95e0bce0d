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
  reconstructs ``P`` to 1e-9 (so not for defective or badly non-normal chains).  A real
  chain's complex eigenvalues come in conjugate pairs; the basis is kept in *real form*
  (columns ``Re v, Im v`` for the pair ``v, v̄``, as LAPACK returns it), where ``Λ`` becomes
  ``2 x 2`` rotation-scaling blocks and every product is a real one (a complex GEMM costs
  about five real ones here).  An elementwise multiplier ``F(λ_a μ_b)`` of the complex
  coordinates (``1 / (1 - λ μ)``, ...) acts on the real ones as ``Re F ⊙ Y ± Im F ⊙ Y[swap]``
  (:class:`PairMultiplier`); with both chains having complex pairs the complex basis is used.
* ``"half-schur"``: one chain has a basis, the other does not (an optimizer's pursuer is
  often nearly deterministic, hence defective, against a reversible evader).  With
  ``P = U T U^*`` (complex Schur, the unit eigenvalue first) and ``Q = W diag(μ) W^{-1}``,
  in the coordinates ``Y = U^* X W^{-T}`` the operator is ``Y - T Y diag(μ)``: column
  ``b`` is the shifted triangular system ``(I - μ_b T) y_b = r_b``, all ``n`` of them one
  back-substitution over the rows of ``T`` (:class:`HalfSchurStein`), blocked so that
  the coupling to the rows already solved is one matrix product per block.
* ``"schur"``: complex Schur forms of both chains and a column-by-column triangular
  Stein solve (Bartels–Stewart style), robust for any pair but BLAS-2 bound.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.linalg as sla
import scipy.sparse as sp

from ..chains import chain_structure, is_reversible, stationary_distributions
from ..errors import InvalidOptionError

__all__ = ["EvaderKernel", "HalfSchurStein", "PairMultiplier", "SpectralBasis",
           "SteinPreconditioner", "evader_kernel", "spectral_basis"]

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
    """``(λ, V, V^{-1}, swap, sign)``: the eigenbasis, in real form when ``P`` is real and
    has complex eigenvalues (``swap``/``sign`` describe the pairs, :class:`SpectralBasis`),
    if it reconstructs ``P`` to ``EIG_RECON_TOL``; else ``None``."""
    lam, V = np.linalg.eig(P)
    swap = sign = None
    if np.iscomplexobj(V) and not np.iscomplexobj(P):
        form = _real_form(lam, V)
        if form is not None:
            lam, V, swap, sign = form
    try:
        Vinv = np.linalg.inv(V)
    except np.linalg.LinAlgError:
        return None
    PV = V @ _block_apply(lam, swap, sign, Vinv)
    recon = np.linalg.norm(PV - P) / max(np.linalg.norm(P), 1e-300)
    if not np.isfinite(recon) or recon > EIG_RECON_TOL:
        return None
    return lam, V, Vinv, swap, sign


def _real_form(lam: np.ndarray, V: np.ndarray):
    """LAPACK's real eigenvector form: for a conjugate pair at ``j, j+1`` (positive
    imaginary part first) the columns ``Re v_j, Im v_j``; both rows carry ``λ_j``.
    ``None`` if the pairs are not laid out so."""
    n = lam.size
    lam_row, Vr = lam.astype(complex), np.array(V.real)
    swap, sign = np.arange(n), np.zeros(n)
    j = 0
    while j < n:
        if lam[j].imag == 0:
            j += 1
            continue
        if lam[j].imag < 0 or j + 1 == n or lam[j + 1] != np.conj(lam[j]):
            return None
        Vr[:, j + 1] = V[:, j].imag
        lam_row[j + 1] = lam[j]
        swap[j], swap[j + 1] = j + 1, j
        sign[j], sign[j + 1] = 1.0, -1.0
        j += 2
    return lam_row, Vr, swap, sign


def _block_apply(lam, swap, sign, Y):
    """``Λ Y`` in the basis's coordinates: ``λ ⊙ Y`` by rows, or in real form the
    ``2 x 2`` blocks ``[[Re λ, Im λ], [-Im λ, Re λ]]`` on each pair of rows."""
    if swap is None:
        return lam[:, None] * Y
    return lam.real[:, None] * Y + (sign * lam.imag)[:, None] * Y[swap]


@dataclass(frozen=True)
class SpectralBasis:
    """``P = V diag(lam) V^{-1}``; ``kind`` is ``"symmetric"`` or ``"eig"``.

    With ``swap`` set the basis is in real form: ``V`` and ``V^{-1}`` are real, a conjugate
    pair ``λ, λ̄`` takes the rows ``j, swap[j]`` (``sign`` ``+1`` and ``-1``, ``0`` for a
    real eigenvalue), both rows carry ``λ`` in ``lam``, and ``V^{-1} P V`` is the
    block-diagonal ``[[Re λ, Im λ], [-Im λ, Re λ]]``."""

    kind: str
    lam: np.ndarray
    V: np.ndarray
    Vinv: np.ndarray
    swap: np.ndarray | None = None
    sign: np.ndarray | None = None

    def complex_form(self) -> SpectralBasis:
        """The same basis with complex eigenvectors (``v = V[:, j] + i V[:, swap[j]]``)."""
        if self.swap is None:
            return self
        j = np.flatnonzero(self.sign > 0)
        k = self.swap[j]
        V = self.V.astype(complex)
        Vinv = self.Vinv.astype(complex)
        v = self.V[:, j] + 1j * self.V[:, k]
        u = (self.Vinv[j] - 1j * self.Vinv[k]) / 2
        V[:, j], V[:, k] = v, v.conj()
        Vinv[j], Vinv[k] = u, u.conj()
        lam = self.lam.copy()
        lam[k] = lam[j].conj()
        return SpectralBasis(self.kind, lam, V, Vinv)


class PairMultiplier:
    r"""An elementwise multiplier ``Y ↦ F ⊙ Y`` of the complex spectral coordinates
    (``F[a, b] = f(λ_a μ_b)``), applied in the coordinates actually used.

    In real form on the rows (the pursuer's basis, ``axis=-2``) a pair ``j, j'`` of rows
    holds ``(2 Re y, -2 Im y)`` of the complex coordinate ``y``, and ``F y`` becomes

        out[j] = Re F · Y[j] + Im F · Y[j'],   out[j'] = -Im F · Y[j] + Re F · Y[j'],

    i.e. ``Fr ⊙ Y + Fi ⊙ Y[swap]`` with ``Fi = sign · Im F``; its transpose (for the adjoint
    operators) is ``Fr ⊙ Y - Fi ⊙ Y[swap]``.  The same along columns (``axis=-1``) for the
    evader's basis.  Stacks ``(k, n, n)`` are accepted.
    """

    def __init__(self, F: np.ndarray, swap=None, sign=None, axis: int = -2):
        self.axis = axis if swap is not None else None
        self.swap = swap
        if swap is None:
            self.F = F if np.iscomplexobj(F) and np.any(F.imag) else np.real(F)
            return
        s = sign[:, None] if axis == -2 else sign[None, :]
        self.Fr, self.Fi = np.real(F).copy(), s * np.imag(F)

    def __call__(self, Y: np.ndarray, transpose: bool = False) -> np.ndarray:
        if self.axis is None:
            return Y * self.F
        Ys = Y[..., self.swap, :] if self.axis == -2 else Y[..., self.swap]
        return self.Fr * Y - self.Fi * Ys if transpose else self.Fr * Y + self.Fi * Ys

    def terms(self):
        """``F ⊙ (a b^T) = Σ_t F_t ⊙ (a[pa_t] b[pb_t]^T)``: a list of ``(F_t, pa_t, pb_t)``
        (``None`` for no permutation) — for formulas that contract the rank-one ``a b^T``
        before forming it (:meth:`KrylovSystem.rank_one_contractions`)."""
        if self.axis is None:
            return [(self.F, None, None)]
        if self.axis == -2:
            return [(self.Fr, None, None), (self.Fi, self.swap, None)]
        return [(self.Fr, None, None), (self.Fi, None, self.swap)]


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


@dataclass(frozen=True)
class EvaderKernel:
    r"""A low-rank form, fixed by the evader, of the capacitance matrix's multiplier.

    The capacitance matrix of the meeting-time system (:mod:`meetingtime.linsolve.krylov`)
    is ``K[i, k] = Σ_{a,b} V[i,a] W[i,b] Rt[a,b] V^{-1}[a,k] W^{-1}[b,k]`` with
    ``Rt[a, b] = h(λ_a μ_b)``, ``h(z) = z / (1 - z)`` (``λ`` the pursuer's eigenvalues,
    ``μ`` the evader's).  For every ``|λ| <= 1`` the row ``b ↦ h(λ μ_b)`` over the evader's
    eigenvalues ``μ_b ≠ 1`` lies, to relative accuracy ``tol``, in the span of the ``r``
    orthonormal columns of ``G``: ``h(λ_a μ_b) = Σ_t c_t(λ_a) G[b, t]`` with
    ``c(λ_a) = Rt[a, :] G``.  Hence

        K ≈ Σ_t (V diag(c_t) V^{-1}) ∘ B_t + (V diag(Rt[:, u]) V^{-1}) ∘ (w_u ŵ_u^T),
        B_t = W diag(G[:, t]) W^{-1},

    the evader's unit eigenvalue's column ``u`` (where ``h`` has its pole at ``λ = 1``, the
    pair deflated) taken exactly.  The ``B_t`` are the evader's, built once; each pursuer
    costs ``r + 1`` matrix products, against two per application of ``K`` in GMRES.

    ``G`` comes from the SVD of ``h(λ_s μ_b)`` sampled on the unit circle (clustered near
    ``λ = 1``, where the rows vary fastest): for fixed ``μ`` the error of the projection is
    analytic in ``λ`` on ``|λ| < 1 / max|μ_b|`` (``b ≠ u``), so its maximum over the disk is
    on the circle.  At the 20 x 20 grid's RW evader (``μ_2 = 0.9948``) ``r`` is 13, 19, 25
    and 37 for ``tol = 1e-4, 1e-6, 1e-8, 1e-12`` (16 at 10 x 10 for ``1e-6``).
    """

    G: np.ndarray            # (n, r), orthonormal columns, row `unit` zero
    B: np.ndarray            # (r, n, n), in the working precision (single by default)
    unit: int                # the evader's unit eigenvalue's index
    B_unit: np.ndarray       # (n, n): outer(W[:, unit], W^{-1}[unit, :])
    singular_values: np.ndarray
    basis: SpectralBasis     # the evader's basis these were built from

    @property
    def rank(self) -> int:
        return self.G.shape[1]


KERNEL_TOL = 1e-6
KERNEL_MAX_BYTES = 2**28


def _circle_samples(m: int = 2048, clustered: int = 256) -> np.ndarray:
    """Points of the unit circle: ``m`` equally spaced, and ``2 clustered`` more at angles
    ``±10^-6 .. ±0.3`` (geometric) around ``λ = 1``."""
    t = np.geomspace(1e-6, 0.3, clustered)
    theta = np.concatenate([np.linspace(0, 2 * np.pi, m, endpoint=False), t, -t])
    return np.exp(1j * theta)


def evader_kernel(basis: SpectralBasis | None, tol: float = KERNEL_TOL,
                  max_bytes: int = KERNEL_MAX_BYTES,
                  dtype=np.float32) -> EvaderKernel | None:
    """The :class:`EvaderKernel` of an evader's basis, or ``None`` where it does not apply:
    no basis, a basis that is not real (complex eigenvalues), not exactly one unit
    eigenvalue, another eigenvalue of modulus 1 (``-1``: a periodic evader), or ``B``
    larger than ``max_bytes``.  ``dtype`` is the precision of ``B``
    and of the products of :meth:`SteinPreconditioner.capacitance_approximation`: single
    by default (a preconditioner), ``np.float64`` to check the formula to rounding.

    Raises
    ------
    InvalidOptionError
        If ``tol`` is not in ``(0, 1)`` or ``dtype`` is not ``float32`` or ``float64``.
    """
    if isinstance(tol, bool) or not isinstance(tol, (int, float)) or not 0.0 < tol < 1.0:
        raise InvalidOptionError(f"evader_kernel: tol must be a number in (0, 1), got {tol!r}")
    if np.dtype(dtype) not in (np.float32, np.float64):
        raise InvalidOptionError(f"evader_kernel: dtype must be float32 or float64, got {dtype!r}")
    if basis is None or basis.swap is not None or np.iscomplexobj(basis.V) \
            or np.iscomplexobj(basis.lam):
        return None
    mu = np.asarray(basis.lam, float)
    units = np.flatnonzero(np.abs(mu - 1.0) < UNIT_TOL)
    if units.size != 1:
        return None
    u, n = int(units[0]), mu.size
    if np.abs(np.delete(mu, u)).max(initial=0.0) >= 1.0 - UNIT_TOL:
        return None  # a periodic evader (μ = -1): h(λ μ) has a pole on the unit circle
    lam = _circle_samples()
    z = np.outer(lam, np.where(np.arange(n) == u, 0.0, mu))
    S = z / (1.0 - z)
    _, s, Vt = np.linalg.svd(np.vstack([S.real, S.imag]), full_matrices=False)
    r = int(np.sum(s > tol * s[0]))
    if r * n * n * np.dtype(dtype).itemsize > max_bytes:
        return None
    G = Vt[:r].T.copy()
    G[u] = 0.0
    W, Winv = basis.V, basis.Vinv
    B = np.stack([(W * G[:, t]) @ Winv for t in range(r)]).astype(dtype)
    return EvaderKernel(G, B, u, np.outer(W[:, u], Winv[u]), s, basis)


class SteinPreconditioner:
    """Apply ``G^{-1}`` (and ``G``, and the adjoints) of the deflated Stein operator.

    Parameters
    ----------
    P_p, P_e : array_like or sparse
        Pursuer and evader chains.
    kind : {"auto", "symmetric", "eig", "schur"}
        Decomposition to use; ``"auto"`` tries them in that order, and takes
        ``"half-schur"`` before ``"schur"`` when one chain has a basis.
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
        self._basis_q = None  # the evader's basis in use (EvaderKernel checks it)
        if kind != "schur":
            bp = basis_p if basis_p is not None else spectral_basis(P, kind)
            bq = basis_e if basis_e is not None else spectral_basis(Q, kind)
        if bp is not None and bq is not None:
            self.kind = "symmetric" if bp.kind == bq.kind == "symmetric" else "eig"
            if bp.swap is not None and bq.swap is not None:
                bp, bq = bp.complex_form(), bq.complex_form()  # no real form for both
            self._basis_q = bq
            lam, self.V, self.Vinv = bp.lam, bp.V, bp.Vinv
            mu, self.W, self.Winv = bq.lam, bq.V, bq.Vinv
            R = 1.0 - np.outer(lam, mu)
            unit = np.abs(R) < unit_tol
            R[unit] = 1.0
            # the multipliers of the complex coordinates: 1 / R, R, and λ_a μ_b / R_ab
            # (V^{-1} G~^{-1}(P Diag(d) Q^T) W^{-T} = (V^{-1} Diag(d) W^{-T}) ⊙ Rt)
            swap, sign, axis = (bp.swap, bp.sign, -2) if bp.swap is not None else \
                (bq.swap, bq.sign, -1)
            self.div_R = PairMultiplier(1.0 / R, swap, sign, axis)
            self.mul_R = PairMultiplier(R, swap, sign, axis)
            self.mul_Rt = PairMultiplier(np.outer(lam, mu) / R, swap, sign, axis)
            self.n_deflated = int(unit.sum())
            # the deflated pairs (a, b) and their λ_a, μ_b (for the capacitance form of
            # several unit products: KrylovSystem)
            self.unit_pairs = np.argwhere(unit)
            self.unit_values = (lam[self.unit_pairs[:, 0]], mu[self.unit_pairs[:, 1]])
            self._real = not (np.iscomplexobj(self.V) or np.iscomplexobj(self.W))
        elif kind == "auto" and (bp is not None or bq is not None):
            self.kind = "half-schur"
            # X - P X Q^T = (X^T - Q X^T P^T)^T: the Schur side is always the first
            self._half = HalfSchurStein(P, bq, unit_tol) if bq is not None else \
                HalfSchurStein(Q, bp, unit_tol)
            self._transposed = bq is None
            self.n_deflated = self._half.n_deflated
            self._P, self._Q = P, Q  # for the capacitance helpers below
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
        if self.kind == "half-schur":  # through the operator itself, O(n^3)
            return self.inverse(self._P @ (d[:, None] * self._Q.T))
        return self._out(self.V @ self.mul_Rt((self.Vinv * d) @ self.Winv.T) @ self.W.T)

    def diag_inverse_of_sandwich_diag(self, d: np.ndarray) -> np.ndarray:
        """``diag G~^{-1}(P Diag(d) Q^T)``: two products."""
        if self.kind == "half-schur":  # through the operator itself, O(n^3)
            return np.diag(self.inverse(self._P @ (d[:, None] * self._Q.T))).copy()
        Z = self.mul_Rt((self.Vinv * d) @ self.Winv.T)
        return self._out(np.einsum("ib,ib->i", self.V @ Z, self.W))

    def adjoint_inverse_of_diag(self, e: np.ndarray) -> np.ndarray:
        """``G~^{-*}(Diag(e)) = V^{-T} [(V^T Diag(e) W) / R] W^{-1}``."""
        if self.kind == "half-schur":  # through the operator itself, O(n^3)
            return self.inverse_adjoint(np.diag(e))
        return self._out(self.Vinv.T @ self.div_R((self.V.T * e) @ self.W, transpose=True)
                         @ self.Winv)

    def diag_sandwich_of_adjoint_inverse_of_diag(self, e: np.ndarray) -> np.ndarray:
        """``diag(P^T G~^{-*}(Diag(e)) Q) = diag(V^{-T} [(V^T Diag(e) W) ⊙ Rt] W^{-1})``."""
        if self.kind == "half-schur":  # through the operator itself, O(n^3)
            Lam = self.inverse_adjoint(np.diag(e))
            return np.einsum("ib,bi->i", self._P.T @ Lam, self._Q)
        Z = self.mul_Rt((self.V.T * e) @ self.W, transpose=True)
        return self._out(np.einsum("ib,bi->i", self.Vinv.T @ Z, self.Winv))

    def capacitance_approximation(self, kernel: EvaderKernel,
                                  chunk: int = 8) -> np.ndarray | None:
        """``K ≈ Σ_t (V diag(c_t) V^{-1}) ∘ B_t + (V diag(Rt[:, u]) V^{-1}) ∘ B_u`` with
        ``c = Rt G`` (:class:`EvaderKernel`), the capacitance matrix ``K d = diag G~^{-1}(P
        Diag(d) Q^T)`` to the kernel's accuracy; ``None`` where the kernel does not apply
        (not this evader basis, or complex coordinates).  In the pursuer's real form the
        multiplier is ``Fr ⊙ Y + Fi ⊙ Y[swap]`` (:class:`PairMultiplier`), so
        ``V diag(c_t) V^{-1}`` becomes ``(V diag(cr_t) + V[:, swap] diag(ci_t[swap])) V^{-1}``
        with ``cr = Fr G``, ``ci = Fi G`` (``swap`` is an involution); ``chunk`` terms per
        product.  The terms in the kernel's precision, single by default (half the time of
        the products and of the memory traffic; a preconditioner needs no more: at 20 x 20
        the error of ``I + K`` stays below 1e-6 relative, that of the kernel itself)."""
        if self.kind not in ("symmetric", "eig") or not self._real \
                or self._basis_q is not kernel.basis:
            return None
        m = self.mul_Rt
        if m.axis is None:
            Fr, Fi, swap = m.F, None, None
        elif m.axis == -2:
            Fr, Fi, swap = m.Fr, m.Fi, m.swap
        else:
            return None
        dt = kernel.B.dtype
        V, Vinv, n = self.V.astype(dt), self.Vinv.astype(dt), self.V.shape[0]
        Vs = V[:, swap] if swap is not None else None

        def left(cr, ci):  # V diag(c_t) + V[:, swap] diag(ci_t[swap]), stacked over t
            out = cr.T.astype(dt)[:, None, :] * V[None]
            if ci is not None:
                out += ci[swap].T.astype(dt)[:, None, :] * Vs[None]
            return out

        u = kernel.unit
        K = (left(Fr[:, u:u + 1], None if Fi is None else Fi[:, u:u + 1])[0] @ Vinv) \
            * kernel.B_unit
        Cr = Fr @ kernel.G
        Ci = None if Fi is None else Fi @ kernel.G
        for t0 in range(0, kernel.rank, chunk):
            sl = slice(t0, min(kernel.rank, t0 + chunk))
            L = left(Cr[:, sl], None if Ci is None else Ci[:, sl])
            A = (L.reshape(-1, n) @ Vinv).reshape(L.shape)
            K += np.einsum("tik,tik->ik", A, kernel.B[sl])
        return K

    # --- spectral coordinates ----------------------------------------------------------
    def _out(self, Y):
        return Y if self._real else Y.real

    def inverse(self, C: np.ndarray) -> np.ndarray:
        """``G^{-1}(C)``: ``V [(V^{-1} C W^{-T}) / (1 - λ μ^T)] W^T``."""
        if self.kind == "half-schur":
            return self._half_apply("inverse", C)
        if self.kind == "schur":
            return self._schur_inverse(C)
        return self._out(self.V @ self.div_R(self.Vinv @ C @ self.Winv.T) @ self.W.T)

    def inverse_adjoint(self, C: np.ndarray) -> np.ndarray:
        """``G^{-*}(C)``: ``V^{-T} [(V^T C W) / (1 - λ μ^T)] W^{-1}``."""
        if self.kind == "half-schur":
            return self._half_apply("inverse_adjoint", C)
        if self.kind == "schur":
            return self._schur_inverse_adjoint(C)
        return self._out(self.Vinv.T @ self.div_R(self.V.T @ C @ self.W, transpose=True)
                         @ self.Winv)

    def forward(self, X: np.ndarray) -> np.ndarray:
        """``G(X)`` (the exact inverse of :meth:`inverse`), for warm starts."""
        if self.kind == "half-schur":
            return self._half_apply("forward", X)
        if self.kind == "schur":
            Y = self.Up.conj().T @ X @ self.Uq.conj()
            Y = Y - self.T @ Y @ self.S.T + self.F * Y
            return (self.Up @ Y @ self.Uq.T).real
        return self._out(self.V @ self.mul_R(self.Vinv @ X @ self.Winv.T) @ self.W.T)

    def forward_adjoint(self, X: np.ndarray) -> np.ndarray:
        """``G*(X)``."""
        if self.kind == "half-schur":
            return self._half_apply("forward_adjoint", X)
        if self.kind == "schur":
            Z = self.Up.T @ X @ self.Uq
            Z = Z - self.T.T @ Z @ self.S + self.F * Z
            return (self.Up.conj() @ Z @ self.Uq.conj().T).real
        return self._out(self.Vinv.T @ self.mul_R(self.V.T @ X @ self.W, transpose=True)
                         @ self.Winv)

    def _half_apply(self, name: str, X: np.ndarray) -> np.ndarray:
        if self._transposed:
            return getattr(self._half, name)(X.T).T
        return getattr(self._half, name)(X)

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


class HalfSchurStein:
    r"""The deflated Stein operator ``G~(X) = X - P X Q^T + (deflation)`` with ``P`` in
    complex Schur form and ``Q`` diagonalised.

    With ``P = U T U^*`` (``T`` upper triangular; :func:`scipy.linalg.schur` sorted so
    that the eigenvalues at 1 come first, whose Schur vector is then the constant one) and
    ``Q = W diag(μ) W^{-1}`` (a :class:`SpectralBasis`, complex form),
    ``X Q^T = (X W^{-T}) diag(μ) W^T``, so in ``Y = U^* X W^{-T}``

        G~(X) = U (Y - T Y diag(μ) + F ⊙ Y) W^T,      F_ib = [|1 - T_ii μ_b| < tol],

    ``F`` deflating the vanishing factors as :class:`SteinPreconditioner` does.  Row
    ``i`` of ``Y - T Y diag(μ) + F ⊙ Y = R`` reads

        Y_i ⊙ (1 + F_i - T_ii μ) = R_i + (T_{i, >i} Y_{>i}) ⊙ μ,

    a back-substitution over the rows, every column at once; blocks of ``block`` rows take
    their coupling to the rows below in one product.  The adjoint ``G~*(X) = X - P^T X Q +
    (deflation)`` is, in ``Z = U^T X W``, ``Z - T^T Z diag(μ) + F ⊙ Z`` with
    ``X = conj(U) Z W^{-1}``: a forward substitution.  ``O(n^3)`` as the column-by-column
    Bartels–Stewart solve of the two-Schur form, but matrix products instead of ``n``
    triangular solves with ``n x n`` copies; with a real basis ``W`` (a reversible ``Q``)
    the products with it are real ones.
    """

    def __init__(self, P: np.ndarray, basis: SpectralBasis, unit_tol: float = UNIT_TOL,
                 block: int = 48):
        self.T, self.U, _ = sla.schur(P.astype(complex), output="complex",
                                      sort=lambda z: abs(z - 1.0) < unit_tol)
        b = basis.complex_form()
        self.mu, self.W, self.Winv = b.lam.astype(complex), b.V, b.Vinv
        self._Ur, self._Ui = self.U.real.copy(), self.U.imag.copy()
        fac = 1.0 - np.outer(np.diag(self.T), self.mu)
        self.F = (np.abs(fac) < unit_tol).astype(float)
        self.D = fac + self.F  # the diagonal of each shifted triangular system
        self.n_deflated = int(self.F.sum())
        self.block = int(block)

    def _back(self, R: np.ndarray) -> np.ndarray:
        """``Y`` with ``Y - T Y diag(μ) + F ⊙ Y = R`` (``T`` upper triangular)."""
        T, mu, D, n = self.T, self.mu, self.D, self.T.shape[0]
        Y = np.zeros_like(R)
        for a in range(((n - 1) // self.block) * self.block, -1, -self.block):
            b = min(n, a + self.block)
            acc = R[a:b] + (T[a:b, b:] @ Y[b:]) * mu if b < n else R[a:b].copy()
            for i in range(b - 1, a - 1, -1):
                Y[i] = (acc[i - a] + (T[i, i + 1:b] @ Y[i + 1:b]) * mu) / D[i]
        return Y

    def _forward_subst(self, R: np.ndarray) -> np.ndarray:
        """``Z`` with ``Z - T^T Z diag(μ) + F ⊙ Z = R``."""
        T, mu, D, n = self.T, self.mu, self.D, self.T.shape[0]
        Z = np.zeros_like(R)
        for a in range(0, n, self.block):
            b = min(n, a + self.block)
            acc = R[a:b] + (T[:a, a:b].T @ Z[:a]) * mu if a else R[a:b].copy()
            for i in range(a, b):
                Z[i] = (acc[i - a] + (T[a:i, i] @ Z[a:i]) * mu) / D[i]
        return Z

    @staticmethod
    def _left(A: np.ndarray, B: np.ndarray) -> np.ndarray:
        """``A @ B`` for complex ``A``; a real ``B`` in two real products."""
        if np.iscomplexobj(B):
            return A @ B
        return (A.real @ B) + 1j * (A.imag @ B)

    def _to(self, X: np.ndarray, adjoint: bool) -> np.ndarray:
        """``U^* X W^{-T}``, or ``U^T X W`` for the adjoint (``X`` real)."""
        B = X @ (self.W if adjoint else self.Winv.T)
        if np.iscomplexobj(B):
            return (self.U.T if adjoint else self.U.conj().T) @ B
        return self._Ur.T @ B + (1j if adjoint else -1j) * (self._Ui.T @ B)

    def _back_to(self, Y: np.ndarray, adjoint: bool) -> np.ndarray:
        """``Re(U Y W^T)``, or ``Re(conj(U) Z W^{-1})`` for the adjoint."""
        Z = self._left(Y, self.Winv if adjoint else self.W.T)
        if adjoint:
            return self._Ur @ Z.real + self._Ui @ Z.imag
        return self._Ur @ Z.real - self._Ui @ Z.imag

    def inverse(self, C: np.ndarray) -> np.ndarray:
        """``G~^{-1}(C) = U Y W^T`` with ``Y`` from :meth:`_back` of ``U^* C W^{-T}``."""
        return self._back_to(self._back(self._to(C, False)), False)

    def inverse_adjoint(self, C: np.ndarray) -> np.ndarray:
        """``G~^{-*}(C) = conj(U) Z W^{-1}`` with ``Z`` from ``U^T C W``."""
        return self._back_to(self._forward_subst(self._to(C, True)), True)

    def forward(self, X: np.ndarray) -> np.ndarray:
        """``G~(X)``."""
        Y = self._to(X, False)
        return self._back_to(Y - (self.T @ Y) * self.mu + self.F * Y, False)

    def forward_adjoint(self, X: np.ndarray) -> np.ndarray:
        """``G~*(X)``."""
        Z = self._to(X, True)
        return self._back_to(Z - (self.T.T @ Z) * self.mu + self.F * Z, True)
