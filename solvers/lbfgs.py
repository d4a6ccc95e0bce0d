r"""A limited-memory BFGS model for SQP on graphs with many edges (``hessian="lbfgs"``).

The dense model of :mod:`solvers.sqp` stores ``B`` (``m x m``) and every QP backend
factorises it: ``O(m^3)`` per QP, seconds per QP from a few thousand edge variables (the
``scaling`` suite's random geometric graphs), and at ``m = 6,676, 16,892`` ``B`` alone
takes 0.36 and 2.3 GB.  Here ``B`` is kept as the compact limited-memory BFGS
matrix (Byrd, Nocedal & Schnabel 1994, eq. 2.17) of the last ``memory`` pairs
``(s_i, r_i)``,

    B = σ I - W N^{-1} W^T,    W = [σ S, R],    N = [[σ S^T S, L], [L^T, -D]],

``L`` the strictly lower part of ``S^T R``, ``D`` its diagonal, ``σ = s^T r / s^T s`` of the
latest pair (the curvature along the last step; ``r`` is Powell's damped ``y``, ``s^T r >=
0.2 s^T B s``, as in the dense model, so every pair has positive curvature and ``B`` is
positive definite).  Not the usual ``r^T r / s^T r``: that is the *largest* curvature
``R`` has seen, and in the directions the pairs do not span the QP then takes gradient
steps of length ``|g| / σ`` — on the 4 x 4 grid every step stayed near 1e-3 inside a
region of 0.1, ``ρ ≈ 1``, and 1,000 iterations ended at 21.26 against the minimum 17.37
(an ad hoc check while writing this); the trust region, not ``σ``, keeps steps safe.  Written as
``B = σ I + U Λ U^T`` (``W = Q R_W`` thin QR, ``-R_W N^{-1} R_W^T = V Λ V^T``, ``U = Q V``,
at most ``2 · memory`` columns), the QP sees ``B_+ = σ I + U Λ_+ U^T`` (negative
eigenvalues dropped: ``B_+ >= B``, a model that over-estimates the curvature where BFGS
had lowered it below ``σ``, so the step is shorter, never wrong), posed *lifted* on
``(d, w)`` with ``w = Λ_+^{1/2} U^T d``:

    min  g^T d + ½ σ |d|^2 + ½ |w|^2
    s.t. A_eq d = 0,   Λ_+^{1/2} U^T d - w = 0,   lb <= d <= ub,   |w_i| <= c_i,

``c_i = λ_i^{1/2} Σ_e |U_ei| max(|lb_e|, |ub_e|)`` (implied by the box on ``d``, so it only
keeps the bounds finite), scaled by the trust-region radius (:func:`lifted_qp`). That QP has
``m + r`` variables and ``2n - 1 + r`` equality rows with ``O(m r)`` nonzeros: a sparse
backend (clarabel, osqp, piqp, ...) solves it in time about linear in ``m``. Memory:
``O(m · memory)``.
"""

from __future__ import annotations

import numpy as np
import scipy.sparse as sp

from meetingtime import InvalidOptionError

from .qp import QPResult, get_backend, solve_qp

__all__ = ["LBFGSModel", "check_sparse_backend", "lifted_qp", "powell_damped"]


def powell_damped(Bs: np.ndarray, s: np.ndarray, y: np.ndarray) -> np.ndarray | None:
    """Powell's damped ``r = θ y + (1 - θ) B s`` with ``s^T r >= 0.2 s^T B s`` (Nocedal &
    Wright, Procedure 18.2), ``None`` where ``s^T B s`` vanishes (no update)."""
    sBs = float(s @ Bs)
    if sBs <= 1e-300:
        return None
    sy = float(s @ y)
    theta = 1.0 if sy >= 0.2 * sBs else 0.8 * sBs / (sBs - sy)
    return theta * y + (1 - theta) * Bs


def check_sparse_backend(backend: str) -> None:
    """The lifted QP is sparse: a dense backend would densify ``(m + r)^2`` entries."""
    if not get_backend(backend).SPARSE:
        raise InvalidOptionError(f"hessian='lbfgs' poses a sparse lifted QP; {backend!r} is a "
                                 "dense backend (use clarabel, osqp, piqp, proxqp, ...)")


class LBFGSModel:
    """``B = σ I + U Λ U^T`` from the last ``memory`` damped BFGS pairs.

    Parameters
    ----------
    m : int
        Number of variables.
    sigma : float
        ``σ`` of the initial model ``B = σ I`` (before any pair).
    memory : int
        Pairs kept (the oldest dropped first).
    """

    def __init__(self, m: int, sigma: float, memory: int = 10):
        if memory < 1:
            raise InvalidOptionError(f"memory must be a positive integer, not {memory!r}")
        self.m, self.sigma, self.memory = m, float(sigma), int(memory)
        self.S: list[np.ndarray] = []
        self.R: list[np.ndarray] = []
        self.U = np.zeros((m, 0))
        self.lam = np.zeros(0)

    def __matmul__(self, d: np.ndarray) -> np.ndarray:
        """``B d`` (the exact compact matrix, negative ``Λ`` included)."""
        return self.sigma * d + self.U @ (self.lam * (self.U.T @ d))

    def update(self, s: np.ndarray, y: np.ndarray) -> None:
        """Add the pair ``(s, r)``, ``r`` Powell's damping of ``y`` (``s^T r >= 0.2 s^T B s``)."""
        r = powell_damped(self @ s, s, y)
        if r is None:
            return
        self.S.append(np.asarray(s, float))
        self.R.append(np.asarray(r, float))
        if len(self.S) > self.memory:
            self.S.pop(0)
            self.R.pop(0)
        self.sigma = float(s @ r) / float(s @ s)
        self._factor()

    def _factor(self) -> None:
        S, R = np.column_stack(self.S), np.column_stack(self.R)
        SR = S.T @ R
        L, D = np.tril(SR, -1), np.diag(np.diag(SR))
        N = np.block([[self.sigma * (S.T @ S), L], [L.T, -D]])
        Q, RW = np.linalg.qr(np.hstack([self.sigma * S, R]))
        C = -RW @ np.linalg.solve(N, RW.T)
        lam, V = np.linalg.eigh((C + C.T) / 2)
        self.U, self.lam = Q @ V, lam

    def dense(self) -> np.ndarray:
        """``B`` as an ``m x m`` array (tests and small problems only)."""
        return self.sigma * np.eye(self.m) + (self.U * self.lam) @ self.U.T


def lifted_qp(model: LBFGSModel, g: np.ndarray, A, lb: np.ndarray, ub: np.ndarray,
              backend: str, **kw) -> QPResult:
    """The trust-region QP with ``B_+`` of ``model``, posed lifted (module docstring).

    Returns the :class:`QPResult` of the step ``d`` (the first ``m`` variables) with
    ``y`` the multipliers of ``A_eq d = 0`` only."""
    check_sparse_backend(backend)
    m = g.size
    # posed on δ = d / Δ (Δ = max ub, the trust-region radius), the objective divided by Δ:
    # g^T δ + ½ Δ δ^T B δ, with the same multipliers.  An interior-point or ADMM backend's
    # absolute tolerance is then relative to the region: unscaled, a region of 1e-7 got
    # steps of 3e-10, the backend's noise, and SQP stopped short of ``tol``
    delta = max(float(np.max(ub)), 1e-300)
    lb, ub = lb / delta, ub / delta
    keep = model.lam > 1e-12 * model.sigma
    U, lam = model.U[:, keep], delta * model.lam[keep]
    r = lam.size
    root = np.sqrt(lam)
    H = sp.diags(np.r_[np.full(m, delta * model.sigma), np.ones(r)]).tocsc()
    A = sp.csr_array(A)
    top = sp.hstack([A, sp.csr_array((A.shape[0], r))])
    lift = sp.hstack([sp.csr_array(U.T * root[:, None]), -sp.eye(r)])
    c = root * (np.abs(U).T @ np.maximum(np.abs(lb), np.abs(ub)))
    initvals = kw.pop("initvals", None)
    if initvals is not None:
        initvals = np.asarray(initvals, float) / delta
        initvals = np.r_[initvals, root * (U.T @ initvals)]
    res = solve_qp(H, np.r_[g, np.zeros(r)], sp.vstack([top, lift]).tocsc(),
                   np.zeros(A.shape[0] + r), np.r_[lb, -c], np.r_[ub, c], backend,
                   initvals=initvals, **kw)
    if res.found:
        res.x = delta * res.x[:m]
        res.y = None if res.y is None else res.y[:A.shape[0]]
    return res
