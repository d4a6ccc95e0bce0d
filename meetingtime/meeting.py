"""Meeting times, mean meeting time, hitting times, Kemeny constant, and derivatives.

Notation of the paper: ``P_p`` pursuer, ``P_e`` evader, ``M[i, j]`` the meeting time with
the pursuer at ``i`` and the evader at ``j``, ``X~ = offdiag(M)``,
``M = 1 1^T + P_p X~ P_e^T`` (proof of Theorem 1), and the mean meeting time
``F = π_p^T M π_e`` (Definition 1).
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp

from .chains import (
    chain_structure,
    check_distribution,
    stationary_distribution,
    validate_chain,
)
from .errors import (
    DimensionMismatchError,
    InvalidChainError,
    MethodFallbackWarning,
    SolverError,
    UnknownMethodError,
)
from .finiteness import finite_pairs
from .linsolve import DENSE_MAX_N, MeetingSystem, factorize
from .linsolve.base import _sandwich
from .reduction import reduction_hitting_times

__all__ = [
    "MeetingTimes",
    "hitting_times",
    "kemeny_constant",
    "mean_meeting_time",
    "mean_meeting_time_grad",
    "mean_meeting_time_hvp",
    "meeting_system",
    "meeting_times",
    "solve_meeting_times",
]


def _validate_pair(P_p, P_e, stochastic: bool = True):
    P_p = validate_chain(P_p, name="P_p", stochastic=stochastic)
    P_e = validate_chain(P_e, name="P_e")
    if P_p.shape != P_e.shape:
        raise DimensionMismatchError(
            f"pursuer and evader live on different node counts: P_p is {P_p.shape[0]} x "
            f"{P_p.shape[0]}, P_e is {P_e.shape[0]} x {P_e.shape[0]}"
        )
    return P_p, P_e


def _offdiag(X: np.ndarray) -> np.ndarray:
    Y = X.copy()
    np.fill_diagonal(Y, 0.0)
    return Y


@dataclass
class MeetingTimes:
    """Meeting times of a pair of chains with the system that produced them.

    Attributes
    ----------
    M : ndarray
        ``(n, n)`` meeting times, ``inf`` where the pair never meets almost surely.
    finite : ndarray of bool
        Where ``M`` is finite (Theorem 1, by graph search).
    system : MeetingSystem
        The factorised system; solves further right-hand sides and adjoints.
    """

    M: np.ndarray
    finite: np.ndarray
    system: MeetingSystem

    @property
    def method(self) -> str:
        return self.system.method

    @property
    def residual(self) -> float:
        """Relative residual of the finite part, ``||L_U(M) - 1 1^T||_F / ||M||_F``."""
        X = np.where(self.finite, self.M, 0.0)
        C = np.where(self.finite, 1.0, 0.0)
        return self.system.residual(X, C)


def meeting_system(P_p, P_e, method: str = "auto", *, stochastic: bool = True,
                   finite: np.ndarray | None = None, **options) -> MeetingSystem:
    """Validate the pair, decide finiteness (Theorem 1) and factor the system.

    ``stochastic=False`` accepts a nonnegative pursuer matrix whose rows need not sum to 1
    (an optimizer's infeasible iterate); the equations stay those of Theorem 1."""
    P_p, P_e = _validate_pair(P_p, P_e, stochastic)
    if finite is None:
        finite = finite_pairs(P_p, P_e)
    return factorize(P_p, P_e, finite, method, **options)


AUTO_SPARSE_FALLBACK_N = 150  # a direct fallback for a stalled Krylov solve up to this n:
# sparse LU on the n^2 system takes ~2 s at n = 100 (bench linsolve)


def _caller_level() -> int:
    """The ``stacklevel`` of the first frame outside the core package, so that a warning
    points at the user's line whichever door they came in by (``meeting_times`` or
    ``solve_meeting_times``)."""
    import os
    import sys

    here = os.path.dirname(os.path.abspath(__file__))
    level, frame = 1, sys._getframe(1)
    while frame is not None and os.path.abspath(frame.f_code.co_filename).startswith(here):
        frame, level = frame.f_back, level + 1
    return level


def solve_meeting_times(
    P_p, P_e, method: str = "auto", *, x0: np.ndarray | None = None, system=None,
    stochastic: bool = True, finite: np.ndarray | None = None, **options
) -> MeetingTimes:
    """Like :func:`meeting_times` but returns a :class:`MeetingTimes` carrying the system
    (for adjoint solves) and accepting a warm start ``x0`` (e.g. a previous ``M``)."""
    if system is None:
        system = meeting_system(P_p, P_e, method, stochastic=stochastic, finite=finite,
                                **options)
    finite = system.finite
    C = finite.astype(float)
    if x0 is not None:
        x0 = np.where(finite & np.isfinite(x0), x0, 1.0)
    try:
        X = system.solve(C, x0=x0)
    except SolverError as exc:
        # Krylov stalls on some pairs (nearly periodic or nearly decomposable ones, e.g. a
        # stationary pursuer against a tour); where a direct solve is affordable it
        # answers instead, and says so: in the system's notes, and by a warning when the
        # method was asked for by name
        n = system.finite.shape[0]
        if system.method != "krylov" or n > AUTO_SPARSE_FALLBACK_N:
            raise
        used = "dense" if n <= DENSE_MAX_N else "sparse"
        system = meeting_system(P_p, P_e, used, stochastic=stochastic, finite=finite)
        note = f"{method}: krylov failed ({exc}); solved by method={used!r}"
        system.stats.notes.append(note)
        if method != "auto":
            warnings.warn(note, MethodFallbackWarning, stacklevel=_caller_level())
        X = system.solve(C)
    M = np.where(finite, X, np.inf)
    return MeetingTimes(M, finite, system)


def meeting_times(P_p, P_e, method: str = "auto", **options) -> np.ndarray:
    """The meeting-time matrix ``M`` (Theorem 1).

    ``vec(M) = (I - (P_e ⊗ P_p) E)^{-1} 1`` on the pairs that meet almost surely, and
    ``inf`` on the others (decided by graph search on the Kronecker graph, Theorem 1
    (ii)-(iii), not by a failed solve).

    Parameters
    ----------
    P_p, P_e : array_like or scipy.sparse matrix
        Pursuer and evader transition matrices on the same ``n`` nodes.
    method : str
        ``"auto"`` (default), ``"dense"`` (the paper's Kronecker formula), ``"sparse"``
        (sparse LU on the off-diagonal pairs) or ``"krylov"`` (matrix-free GMRES);
        see :func:`meetingtime.linsolve.available_methods`.
    **options
        Passed to the method (e.g. ``rtol``, ``memory_limit``).

    Returns
    -------
    ndarray
        ``M[i, j]``: expected first meeting time (at ``t >= 1``) with the pursuer starting
        at ``i`` and the evader at ``j``.
    """
    return solve_meeting_times(P_p, P_e, method, **options).M


def _distribution(pi, P, name: str) -> np.ndarray:
    """``pi`` checked to be stationary for ``P``, or ``P``'s unique stationary distribution."""
    return stationary_distribution(P) if pi is None else check_distribution(pi, P, name=name)


def _weights(P_p, P_e, pi_p, pi_e):
    return _distribution(pi_p, P_p, "pi_p"), _distribution(pi_e, P_e, "pi_e")


def _weighted_sum(W: np.ndarray, M: np.ndarray) -> float:
    """``sum W ⊙ M`` with pairs of zero weight ignored (so ``0 · inf`` counts as 0)."""
    mask = W > 0
    return float(np.sum(W[mask] * M[mask]))


def mean_meeting_time(P_p, P_e, pi_p=None, pi_e=None, method: str = "auto", **options) -> float:
    """Mean meeting time ``F = π_p^T M π_e = (π_e ⊗ π_p)^T vec(M)`` (Definition 1).

    ``pi_p``, ``pi_e`` default to the chains' own stationary distributions and must be
    given where those are not unique (:class:`NonUniqueStationaryError` otherwise); a
    given distribution is checked to be stationary.  Returns ``inf`` when a pair of
    positive weight never meets.
    """
    P_p, P_e = _validate_pair(P_p, P_e)
    pi_p, pi_e = _weights(P_p, P_e, pi_p, pi_e)
    mt = solve_meeting_times(P_p, P_e, method, **options)
    return _weighted_sum(np.outer(pi_p, pi_e), mt.M)


def _identity_like(P):
    n = P.shape[0]
    return sp.eye_array(n, format="csr") if sp.issparse(P) else np.eye(n)


HITTING_METHODS = ("auto", "reduction", "fundamental", "meeting")
REDUCTION_MAX_N = 1000  # above, the fundamental formula's one LAPACK inverse is the cheaper
# O(n^3) (state reduction takes n log n NumPy steps); a cost bound, not a measured optimum


def hitting_times(P, method: str = "auto") -> np.ndarray:
    """First-passage times ``H[i, j] = E[min{t >= 1 : X_t = j} | X_0 = i]``.

    The diagonal holds return times (``1 / π_j`` for irreducible chains).  By the
    corollary of §III, ``H`` is the meeting-time matrix against a stationary evader
    (``P_e = I``).

    Parameters
    ----------
    method : {"auto", "reduction", "fundamental", "meeting"}
        ``"reduction"``: state reduction (:func:`meetingtime.reduction.reduction_hitting_times`),
        entrywise accurate to rounding even for nearly decomposable chains, ``O(n^3)``,
        irreducible chains.  ``"fundamental"``: ``Z = (I - P + 1 π^T)^{-1}``,
        ``H_ij = (Z_jj - Z_ij + δ_ij)/π_j``, faster by a constant but it subtracts entries
        of size ``1 / coupling`` and loses that many digits on nearly decomposable chains
        (irreducible chains only).  ``"meeting"``: the corollary, through
        :func:`meeting_times` (any chain, ``inf`` where ``j`` is not reached a.s.).
        ``"auto"``: ``"reduction"`` for irreducible chains up to ``REDUCTION_MAX_N``
        states, ``"fundamental"`` above, ``"meeting"`` for the others (the accuracy suite,
        ``meetingtime bench run --suite accuracy``, measures all three).
    """
    P = validate_chain(P)
    if method not in HITTING_METHODS:
        raise UnknownMethodError(
            f"unknown hitting-time method {method!r}; use one of {HITTING_METHODS}"
        )
    irreducible = chain_structure(P).irreducible
    if method in ("reduction", "fundamental") and not irreducible:
        raise InvalidChainError(f"method={method!r} needs an irreducible chain; use 'meeting'")
    if method == "meeting" or not irreducible:
        return meeting_times(P, _identity_like(P))
    Pd = P.toarray() if sp.issparse(P) else P
    n = Pd.shape[0]
    if method == "reduction" or (method == "auto" and n <= REDUCTION_MAX_N):
        return reduction_hitting_times(Pd)
    pi = stationary_distribution(Pd)
    Z = np.linalg.inv(np.eye(n) - Pd + np.outer(np.ones(n), pi))
    return (np.diag(Z)[None, :] - Z + np.eye(n)) / pi[None, :]


def kemeny_constant(P, pi=None, *, convention: str = "paper", method: str = "auto") -> float:
    """Kemeny constant ``K = π^T H π`` (the remark after the corollary of §III).

    ``H`` are the hitting times of :func:`hitting_times` (``method`` is passed on) and
    ``π`` a stationary distribution; the result is ``inf`` when ``π`` charges two
    recurrent classes.

    Identities, with their conditions (tested in ``tests/test_accuracy.py``):

    * ``P`` irreducible (periodic or not): ``K = tr(Z) = 1 + Σ_{k>=2} 1/(1 - λ_k)``,
      ``Z = (I - P + 1 π^T)^{-1}``, ``λ_k`` the eigenvalues of ``P`` other than the
      (simple) eigenvalue 1.
    * ``P`` with transient states: ``π`` vanishes on them, so ``K`` is the Kemeny
      constant of the recurrent class ``C`` that ``π`` charges, ``P_CC``, and the
      identity holds with the eigenvalues of ``P_CC`` only.  ``tr(Z)`` of the whole chain
      (or the sum over all of ``P``'s eigenvalues) is then *not* ``K``: an absorbing state
      reached from transient ones has ``K = 1`` while ``tr(Z) > 1``.

    Parameters
    ----------
    convention : {"paper", "classical"}
        ``"paper"``: first passage at ``t >= 1`` with return times included; a
        Hamiltonian tour on ``n`` nodes gives ``(n + 1)/2``.  ``"classical"``: first
        passage at ``t >= 0`` (``H_jj = 0``), one less.
    pi : array_like, optional
        Stationary distribution (needed for chains with several recurrent classes).
    """
    if convention not in ("paper", "classical"):
        raise UnknownMethodError(f"unknown Kemeny convention {convention!r}")
    P = validate_chain(P)
    pi = stationary_distribution(P) if pi is None else check_distribution(pi, P)
    H = hitting_times(P, method=method)
    K = _weighted_sum(np.outer(pi, pi), H)
    return K if convention == "paper" else K - 1.0


def mean_meeting_time_grad(
    P_p, P_e, pi_p, pi_e, method: str = "auto", **options
) -> tuple[float, np.ndarray]:
    """Value and gradient of ``F(P_p) = π_p^T M(P_p) π_e`` with ``P_e, π_p, π_e`` fixed.

    Adjoint method (NOTES.md): solve ``L*(Λ) = Λ - offdiag(P_p^T Λ P_e) = π_p π_e^T``,
    then ``dF/dP_p = Λ P_e X~^T``.  One forward and one adjoint solve of the same
    factorised system.  Entries whose increase would create a never-meeting pair of
    positive weight are ``+inf`` (the one-sided derivative).  If ``F`` itself is infinite
    the gradient is all NaN.
    """
    P_p, P_e = _validate_pair(P_p, P_e)
    pi_p = check_distribution(pi_p, P_p, name="pi_p")
    pi_e = check_distribution(pi_e, P_e, name="pi_e")
    mt = solve_meeting_times(P_p, P_e, method, **options)
    return _value_and_grad(mt, P_e, np.outer(pi_p, pi_e))[:2]


def _value_and_grad(mt: MeetingTimes, P_e, W: np.ndarray, Lam0: np.ndarray | None = None):
    """``(F, dF/dP_p, Λ)`` (NOTES.md, adjoint gradient); ``Lam0`` (e.g. the adjoint of a
    nearby chain) warm-starts the adjoint solve."""
    n = W.shape[0]
    value = _weighted_sum(W, mt.M)
    if not np.isfinite(value):
        return value, np.full((n, n), np.nan), None
    if Lam0 is not None and not np.all(np.isfinite(Lam0)):
        Lam0 = None
    Lam = mt.system.solve_adjoint(np.where(mt.finite, W, 0.0), x0=Lam0)
    Xt = _offdiag(np.where(mt.finite, mt.M, 0.0))
    G = _lam_q_xt(Lam, P_e, Xt)
    if not mt.system.all_finite:
        inf_ind = (~mt.finite).astype(float)
        np.fill_diagonal(inf_ind, 0.0)
        G[_lam_q_xt(np.abs(Lam), P_e, inf_ind) > 0] = np.inf
    return value, G, Lam


def _lam_q_xt(Lam, P_e, Xt):
    """``Λ P_e X~^T``."""
    LQ = (P_e.T @ Lam.T).T if sp.issparse(P_e) else Lam @ P_e
    return LQ @ Xt.T


def mean_meeting_time_hvp(
    P_p, P_e, pi_p, pi_e, D, method: str = "auto", **options
) -> np.ndarray:
    """Exact Hessian-vector product ``H[D] = d/ds ∇F(P_p + s D)`` at ``s = 0``.

    NOTES.md: solve ``L(Ṁ) = D X~ P_e^T`` and ``L*(Λ̇) = offdiag(D^T Λ P_e)``, then
    ``H[D] = Λ̇ P_e X~^T + Λ P_e offdiag(Ṁ)^T``; two more solves of the same two kinds as
    the gradient.  Needs a finite ``F``.
    """
    P_p, P_e = _validate_pair(P_p, P_e)
    pi_p = check_distribution(pi_p, P_p, name="pi_p")
    pi_e = check_distribution(pi_e, P_e, name="pi_e")
    mt = solve_meeting_times(P_p, P_e, method, **options)
    value, _, Lam = _value_and_grad(mt, P_e, np.outer(pi_p, pi_e))
    if not np.isfinite(value):
        raise InvalidChainError("the Hessian is undefined where the mean meeting time is infinite")
    return _hvp(mt, P_e, Lam, np.asarray(D, dtype=float))


def _hvp(mt: MeetingTimes, P_e, Lam: np.ndarray, D: np.ndarray) -> np.ndarray:
    if D.shape != mt.M.shape:
        raise DimensionMismatchError(f"direction D has shape {D.shape}, expected {mt.M.shape}")
    sys = mt.system
    Xt = _offdiag(np.where(mt.finite, mt.M, 0.0))
    rhs_m = _sandwich(D, Xt, P_e)
    Mdot = sys.solve(np.where(mt.finite, rhs_m, 0.0))
    LQ = (P_e.T @ Lam.T).T if sp.issparse(P_e) else Lam @ P_e
    rhs_l = _offdiag(D.T @ LQ)
    Ldot = sys.solve_adjoint(np.where(sys.finite_off, rhs_l, 0.0))
    return _lam_q_xt(Ldot, P_e, Xt) + LQ @ _offdiag(np.where(mt.finite, Mdot, 0.0)).T
