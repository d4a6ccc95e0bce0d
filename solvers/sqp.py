r"""Sequential quadratic programming over the stochastic-matrix polytope (our method).

Each iteration, at a feasible ``x`` with gradient ``g`` (adjoint method, one forward and
one adjoint solve of the Kronecker system), solves the trust-region QP

    min_d  g^T d + ½ d^T B d
    s.t.   A_eq d = 0,   max(-x, -Δ) <= d <= Δ

(``x + d <= 1`` is implied by the row sums and ``x + d >= 0``; left out, the QP's
equality duals are the KKT multipliers of the problem itself)

with a backend chosen by name (:mod:`solvers.qp`), on the variables that may move: those
at zero whose bound multiplier in the last QP held them there are fixed, and the
reduced QP's answer is certified against the full QP's KKT conditions (:func:`_reduced_qp`),
so the step is the full QP's at the cost of a smaller one.  The constraints are linear, so the
QP step keeps feasibility up to the backend's tolerance; :func:`restore_feasibility`
removes that residue.  ``B`` is a damped BFGS matrix (Powell's damping keeps it positive
definite), the exact Hessian (assembled from ``m`` batched forward solves,
:meth:`PursuerProblem.hessian`, made positive definite by taking absolute eigenvalues), or
— the default, ``"hybrid"`` — BFGS from a scaled identity (like SLSQP, so the first steps
are gradient-like) with the exact Hessian substituted every ``refresh`` accepted steps.
A step is accepted when the actual
decrease is at least ``1e-4`` times the model's; after an accepted step inside the region that
beat the model by more than 1.5 times, the model is scaled by ``curvature_backoff`` (it
over-estimated the curvature along the step); a trial point whose mean meeting time is
infinite (some pair never meets) is rejected and the region shrinks, so the method never
leaves the finite region it started in; so is a trial point where the core's evaluation
fails (``SolverError``: an iterative solve that stopped short of its tolerance, seen at
``n = 400``), and an exact Hessian that fails gives way to a BFGS update. Convergence: the
problem's own KKT residual (least-squares multipliers, :meth:`PursuerProblem.kkt_residual`)
below ``tol``.
"""

from __future__ import annotations

import numpy as np
import scipy.sparse as sp
from scipy.linalg import blas

from meetingtime import (
    EvalCounters,
    InvalidOptionError,
    PursuerProblem,
    SolverError,
    UnknownMethodError,
)

from .lbfgs import LBFGSModel, check_sparse_backend, lifted_qp, powell_damped
from .qp import get_backend, solve_qp
from .result import DesignResult, Timer, finish, restore_feasibility
from .rowsum import solve_qp_eliminating_row_sums

NAME = "sqp"


def _bfgs_update(B: np.ndarray, s: np.ndarray, y: np.ndarray) -> np.ndarray:
    """Powell-damped BFGS: ``r = θ y + (1 - θ) B s`` with ``s^T r >= 0.2 s^T B s``."""
    Bs = B @ s
    r = powell_damped(Bs, s, y)
    if r is None:
        return B
    sBs = float(s @ Bs)
    # two symmetric rank-one updates in place on a copy (BLAS dger on the transposed,
    # Fortran-ordered view; the result is C-ordered like B): no m x m temporaries
    Bt = np.array(B, order="C").T
    Bt = blas.dger(-1.0 / sBs, Bs, Bs, a=Bt, overwrite_a=True)
    Bt = blas.dger(1.0 / float(s @ r), r, r, a=Bt, overwrite_a=True)
    return Bt.T


def _psd(H: np.ndarray, floor: float) -> np.ndarray:
    lam, V = np.linalg.eigh((H + H.T) / 2)
    lam = np.maximum(np.abs(lam), floor)
    return (V * lam) @ V.T


def _face_model(H: np.ndarray, A: np.ndarray, x: np.ndarray, floor: float,
                flip: bool = True) -> np.ndarray:
    r"""A positive definite model that equals the exact Hessian on the current face.

    With ``F = {i : x_i > 0}`` and ``N`` an orthonormal basis of the null space of
    ``A_eq[:, F]`` (the directions that keep the equalities and the active bounds), the
    reduced Hessian ``N^T H_FF N = U diag(λ) U^T`` is what governs a local minimiser
    (second-order conditions); only its negative eigenvalues are flipped:

        B_FF = N U diag(max(|λ|, floor)) U^T N^T + μ (I - N N^T),   B_AA = diag(max(|H_ii|, floor)),

    with ``μ`` the largest of them and no coupling between free and active variables.
    Flipping the eigenvalues of the *whole* ``H`` instead perturbs the reduced Hessian
    wherever ``H`` is indefinite off the face, which costs Newton's fast local convergence.
    """
    import scipy.linalg as sla

    F = np.flatnonzero(x > 0)
    Hs = (H + H.T) / 2
    B = np.diag(np.maximum(np.abs(np.diag(Hs)), floor))
    if F.size == 0:
        return B
    N = sla.null_space(A[:, F])
    if N.shape[1] == 0:
        return B
    lam, U = np.linalg.eigh(N.T @ Hs[np.ix_(F, F)] @ N)
    lam = np.maximum(np.abs(lam) if flip else lam, floor)
    NU = N @ U
    mu = float(lam.max())
    BF = (NU * lam) @ NU.T + mu * (np.eye(F.size) - N @ N.T)
    B[np.ix_(F, F)] = (BF + BF.T) / 2
    return B


def _step_qp(B, g, A, lb, ub, backend, eliminate=None, cols=None, rows=None, **kw):
    """The QP ``min g^T d + ½ d^T B d, A d = 0, lb <= d <= ub``, directly or (``eliminate`` =
    ``(var_row, n, x)``: the P-row of every edge variable, the number of row-sum rows of
    the problem's ``A_eq``, the iterate) with the row sums eliminated
    (:func:`solvers.rowsum.solve_qp_eliminating_row_sums`; the direct QP where that fails).
    ``cols``, ``rows``: the edge variables and ``A_eq`` rows ``g, A, lb, ub`` are restricted
    to (all when ``None``); ``B`` is the whole matrix (restricted here)."""
    if eliminate is not None:
        var_row, n_rs, x = eliminate
        cols = np.arange(g.size) if cols is None else cols
        rows = np.arange(A.shape[0]) if rows is None else rows
        res = solve_qp_eliminating_row_sums(B, g, A, lb, ub, var_row[cols], rows < n_rs,
                                            x[cols], backend, B_index=cols, **kw)
        if res.found:
            return res
        first = res.seconds
        res = solve_qp(B[np.ix_(cols, cols)], g, A, np.zeros(A.shape[0]), lb, ub, backend,
                       **kw)
        res.seconds += first
        return res
    if cols is not None:
        B = B[np.ix_(cols, cols)]
    return solve_qp(B, g, A, np.zeros(A.shape[0]), lb, ub, backend, **kw)


def _reduced_qp(B, g, A, lb, ub, fixed, backend, *, max_rounds: int = 5, eliminate=None,
                **kw):
    r"""The trust-region QP with the variables in ``fixed`` held at ``d_i = 0`` (they sit at
    the bound ``x_i = 0``, so ``lb_i = 0``), and its certificate for the *full* QP.

    With ``d`` and the equality duals ``y`` of the reduced QP, ``d`` solves the full QP
    exactly when every fixed bound's multiplier ``z_i = (g + B d - A^T y)_i`` is ``>= 0``
    (the KKT conditions of the full QP; the free variables satisfy theirs by
    construction).  Fixed variables with ``z_i < 0`` are released and the reduced QP is
    solved again (at most ``max_rounds`` times, then the full QP): the answer is the full
    QP's, from a QP on the free variables only (on 10 x 10 grids about 60 % of the edge
    variables sit at zero near the end, and the dense backend's set-up is cubic in the
    size).  Equality rows left empty by the fixing are dropped (their dual is zero).
    Returns ``(QPResult on all variables, rounds)``.
    """
    m = g.size
    fixed = np.asarray(fixed, bool).copy()
    seconds = 0.0
    x0 = kw.pop("initvals", None)
    for rounds in range(1, max_rounds + 1):
        free = np.flatnonzero(~fixed)
        if free.size == m:
            break
        AF = A[:, free]
        rows = np.flatnonzero(np.diff(AF.indptr) > 0) if sp.issparse(AF) else \
            np.flatnonzero(np.any(AF != 0, axis=1))
        res = _step_qp(B, g[free], AF[rows], lb[free], ub[free], backend, eliminate, free,
                       rows, initvals=None if x0 is None else x0[free], **kw)
        seconds += res.seconds
        if not res.found or res.y is None:
            break
        d = np.zeros(m)
        d[free] = res.x
        y = np.zeros(A.shape[0])
        y[rows] = res.y
        z = g + B @ d - A.T @ y
        scale = max(1.0, float(np.abs(g).max()))
        release = fixed & (z < -1e-10 * scale)
        if not release.any():
            res.x, res.y, res.seconds = d, y, seconds
            return res, rounds
        fixed &= ~release
    res = _step_qp(B, g, A, lb, ub, backend, eliminate, initvals=x0, **kw)
    res.seconds += seconds
    return res, max_rounds + 1


class _Subspace:
    r"""The trust-region QP on the subspace ``Fix(T) = {S z}`` of a symmetry ``T``:

        min_dz (S^T g)^T dz + ½ dz^T (S^T B S) dz   s.t.  (A_eq S)_I dz = 0,
        max_{e ∈ o} lb_e / S_eo <= dz_o <= min_{e ∈ o} ub_e / S_eo,

    with ``I`` a set of independent rows of ``A_eq S`` (pivoted QR; the symmetry makes row
    sums and stationarity equations coincide).  Returns the step ``d = S dz`` and no
    equality duals (they are multipliers of the restricted problem only)."""

    def __init__(self, symmetry, A):
        import scipy.linalg as sla

        self.S = symmetry.basis
        self.St = sp.csr_array(self.S.T)
        AS = (A @ self.S).toarray()
        _, R, piv = sla.qr(AS.T, mode="economic", pivoting=True)
        diag = np.abs(np.diag(R))
        rank = int((diag > 1e-10 * max(diag.max(initial=0.0), 1e-300)).sum())
        self.A = sp.csr_array(AS[np.sort(piv[:rank])])
        self.col = self.S.indices  # orbit of each edge (one entry per row of S)
        self.s = self.S.data

    def solve(self, B, g, lb, ub, backend, **kw):
        k = self.S.shape[1]
        lbz = np.full(k, -np.inf)
        ubz = np.full(k, np.inf)
        np.maximum.at(lbz, self.col, lb / self.s)
        np.minimum.at(ubz, self.col, ub / self.s)
        Bz = (self.St @ (self.St @ B).T).T
        kw.pop("initvals", None)
        res = solve_qp((Bz + Bz.T) / 2, self.St @ g, self.A, np.zeros(self.A.shape[0]),
                       lbz, np.maximum(ubz, lbz), backend, **kw)
        if res.found:
            res.x = self.S @ res.x
        res.y = None
        return res


TREND_WINDOW = 3  # a trend tier's decrease: the largest of the last this many iterations
TREND_START = 4   # ... and only after this many iterations


def normal_tier(tier) -> tuple[float, ...] | None:
    """A cutoff tier ``(x, κ)`` or ``(x, κ, c)`` as floats, a trend tier with ``c = 0``
    written as the pair; None unless ``κ > 0`` (finite unless ``c > 0``) and ``c >= 0`` is
    finite.  The first field (``F_max`` here, ``δ`` in ``solvers.hopping``) is the
    caller's to check."""
    t = tuple(float(v) for v in tier)
    if len(t) == 3 and t[2] == 0:
        t = t[:2]
    if len(t) == 2:
        return t if np.isfinite(t[1]) and t[1] > 0 else None
    return t if len(t) == 3 and t[1] > 0 and np.isfinite(t[2]) and t[2] > 0 else None


def check_cutoff(cutoff) -> tuple[tuple[float, ...], ...]:
    """``cutoff`` of :func:`solve` as a tuple of tiers; ``()`` (never) for ``None``.

    A tier is ``(F_max, κ)`` or a *trend tier* ``(F_max, κ, c)``; ``cutoff`` is one tier
    or a sequence of them.  Raise :class:`meetingtime.InvalidOptionError` unless every
    ``F_max`` is a number (``inf`` allowed), every ``κ > 0`` (finite unless ``c > 0``) and
    every ``c >= 0`` finite; a trend tier with ``c = 0`` is written as the pair."""
    if cutoff is None:
        return ()
    try:
        tiers = [cutoff] if all(np.ndim(v) == 0 for v in cutoff) else list(cutoff)
        tiers = tuple(normal_tier(t) for t in tiers)
        ok = bool(tiers) and all(t is not None and not np.isnan(t[0]) for t in tiers)
    except (TypeError, ValueError):
        ok = False
    if not ok:
        raise InvalidOptionError(f"cutoff must be (F_max, kappa) or (F_max, kappa, c), or a "
                                 f"sequence of such tiers, with a number F_max, kappa > 0 "
                                 f"(finite unless c > 0) and a finite c >= 0, "
                                 f"not {cutoff!r}")
    return tiers


def cutoff_stops(tiers, f: float, kkt: float, trail: list[float]) -> bool:
    """Whether a tier of :func:`check_cutoff` stops the iterate ``f`` with KKT residual
    ``kkt``; ``trail``: the objective at the start of every iteration so far (this one's
    last).  A trend tier ``(F_max, κ, c)`` extrapolates: ``f - c Δ > F_max`` with ``Δ`` the
    largest decrease of the last :data:`TREND_WINDOW` iterations (after
    :data:`TREND_START`), i.e. even a decrease that goes on at least as fast as the
    geometric ``Δ, qΔ, q²Δ, ...`` with ``q = c / (1 + c)`` stays above ``F_max``."""
    for t in tiers:
        f_max, kappa, ahead = t[0], t[1], f  # ahead: f, less the decrease a trend expects
        if len(t) == 3:
            if len(trail) <= TREND_START:
                continue
            recent = np.diff(trail[-TREND_WINDOW - 1:])
            ahead = f - t[2] * max(0.0, float(-recent.min()))
        if kkt <= kappa and ahead > f_max:
            return True
    return False


def default_qp_solver(hessian: str = "hybrid") -> str:
    """The measured-fastest QP backend of each model on the grids: ``daqp`` for the dense
    models (the ``qp`` suite and ``meetingtime bench qp``: fastest on every grid, the row
    sums eliminated), ``piqp`` for the sparse lifted QPs of ``"lbfgs"`` (the ``scaling``
    suite with ``sqp-lbfgs``: the lowest QP time at the same minima, clarabel next).  On
    dense graphs ``scs`` can be faster (``meetingtime bench qp --instances rgg:100:0.34:1``)."""
    return "piqp" if hessian == "lbfgs" else "daqp"


def solve(problem: PursuerProblem, x0: np.ndarray, *, qp_solver: str | None = None,
          hessian: str = "hybrid", tol: float = 1e-8, max_iter: int = 1000,
          time_limit: float | None = None, radius: float = 0.1, qp_eps: float = 1e-10,
          qp_time_limit: float | None = 60.0, record_qps: bool = False, start: str = "",
          refresh: int = 10, newton_switch: float = 0.0, model: str = "eig",
          rounding_steps: int = 5, reduce_qp: bool | str = "auto",
          symmetry=None, curvature_backoff: float | str = "auto",
          eliminate_row_sums: bool | str = "auto", memory: int = 10,
          cutoff=None, callback=None,
          initial_model: str = "identity",
          hessian_time_limit: float | None = 60.0) -> DesignResult:
    """Run SQP from ``x0`` (feasible, finite objective); see the module docstring.

    Parameters
    ----------
    qp_solver : str, optional
        QP backend name (``solvers.qp.available_backends()``); default
        :func:`default_qp_solver` of the model (``daqp``, ``piqp`` for ``"lbfgs"``).
    hessian : {"hybrid", "bfgs", "exact", "lbfgs"}
        ``"hybrid"``: damped BFGS, the exact Hessian every ``refresh`` accepted steps and
        at every step once a step decreased ``F`` by less than ``newton_switch``
        (relative) or the KKT residual fell below ``newton_switch`` (Newton's local
        convergence, where BFGS would crawl).  ``"lbfgs"``: the limited-memory model of
        :mod:`solvers.lbfgs` (the last ``memory`` pairs, ``O(m · memory)`` memory), its
        QP posed lifted and sparse for a sparse backend (``clarabel``, ``osqp``, ``piqp``,
        ...): for graphs with thousands of edges, where a dense ``m x m`` model and its
        ``O(m^3)`` QPs are the cost.  No exact Hessians, no reduced or row-sum-eliminated
        QPs, no symmetry subspace and no curvature backoff with it.
    memory : int
        Pairs kept by ``hessian="lbfgs"``.
    model : {"eig", "face", "face-clip"}
        How an exact Hessian is made positive definite: absolute eigenvalues of the whole
        matrix (default), or exact on the current face (:func:`_face_model`), its negative
        eigenvalues flipped (``"face"``) or clipped to a floor (``"face-clip"``).  On grids
        6 x 6 .. 10 x 10 the face models and ``newton_switch > 0`` cost iterations (the
        ``design`` study runs the defaults).
    tol : float
        Stop when the scaled KKT residual is below ``tol``.
    time_limit : float, optional
        Wall-clock seconds.  The run stops (``time_limit``) before an iteration that the
        last one's duration predicts would end after the limit, and each QP gets the time
        left as its limit where the backend takes one (``qp_time_limit`` at most):
        ``daqp`` and ``quadprog`` have none, and one QP of a dense graph may take tens of
        seconds (the 100-node random geometric graph of the ``scaling`` suite, 2,754 edge
        variables), so checking the clock only between iterations overran the limit.
    radius : float
        Initial trust-region radius (entries of ``P`` lie in ``[0, 1]``).
    rounding_steps : int
        Where the model's decrease falls below ``1e-15 |F|`` (what ``F`` can resolve), a
        step that does not increase ``F`` by more than ``1e-14 |F|`` is accepted and the KKT
        test decides; after this many such steps in a row the run stops (``no_progress``).
    reduce_qp : bool or "auto"
        Solve each QP on the variables that may move (:func:`_reduced_qp`): the variables
        at zero whose bound multiplier in the last QP (``g + B d - A^T y`` at its solution)
        was positive are held at zero, and the result is certified for the full QP
        (released and solved again otherwise), so the step is the full QP's step.  (The
        reduced cost ``g - A^T y`` without the model term, the predictor before, held few
        of the zeros where steps are long, and its QPs there took about as long as the
        full ones; the 20 x 20 solve's QP time halved with the current rule.)
        ``"auto"``: from ``m >= 100`` edge variables (below, a dense QP takes well under a
        millisecond and the bookkeeping costs more than it saves) with an active-set
        backend (``daqp``,
        ``quadprog``: exact zeros and multipliers; an interior-point or ADMM backend's
        inexact multipliers release fixed variables needlessly, one more QP each time: with
        osqp the 6 x 6 run took several times longer).
    eliminate_row_sums : bool or "auto"
        Pose each QP on all but one entry per row of ``P`` (the row sums eliminated,
        :mod:`solvers.rowsum`; the pivots' bounds become two-sided inequality rows): one
        variable fewer per node for a backend whose set-up is cubic in the variables.
        ``"auto"``: from ``m >= 100`` with a backend that declares it
        (``ELIMINATE_ROW_SUMS``: ``daqp``).  The step is the same QP's solution.
    qp_eps : float
        Absolute tolerance passed to the QP backend.
    record_qps : bool
        Keep every QP subproblem in ``extras["qps"]`` (the ``qp`` benchmark suite replays
        them across backends): the whole QP (``H, q, A, b, lb, ub``; the reduced QP
        actually solved is a restriction of it) with the iterate ``x``, the P-row of each
        variable and the number of row-sum rows of ``A`` (for :mod:`solvers.rowsum`).
    curvature_backoff : float or "auto"
        After an accepted step inside the trust region whose actual decrease exceeded
        1.5 times the model's (``ρ > 1.5``), the next model is ``curvature_backoff · B``
        (``0 < curvature_backoff <= 1``; 1 disables).  ``"auto"``: 0.5 with an active-set
        backend (``daqp``, ``quadprog``), 1 otherwise — the smaller models gave inexact
        backends harder QPs on the 3 x 3 grid (``highs`` spent its 60 s QP limit on one,
        ``clarabel`` stopped at a collapsed radius just above ``tol``).  Along such a step the model
        over-estimates the curvature — an exact Hessian whose negative eigenvalues were
        flipped, or BFGS from the scaled identity — and the steps stay short although the
        region allows longer ones; on grids vs the RW evader ``ρ`` stays near 1.5–2 for
        dozens of steps without it.  The ``sqp-no-backoff`` rows of the basins study
        (``meetingtime bench basins``) measure what it buys.
    cutoff : (float, float) or a sequence of such pairs, optional
        ``(F_max, κ)``: stop (status ``"cutoff"``, not a success) at the first iterate whose
        KKT residual is at most ``κ`` and whose objective is above ``F_max``; with several
        tiers ``((F_1, κ_1), (F_2, κ_2), ...)``, at the first iterate that one of them
        stops (a coarse level far above, a fine one just above).  SQP's
        objective only decreases, and near a first-order point little decrease is left:
        from 60 random starts on each of the 6 x 6, 8 x 8 and 10 x 10 grids
        (``meetingtime bench cutoff``) a solve spends the last
        27–38 % of its time (median) at residual ``<= 1e-3``, where its objective is
        within 5.4e-5 of the minimum it reaches (median; 1.9 % at worst, 0.82 % for the
        starts that end within 1 % of the best known).  A run whose minimum cannot beat
        ``F_max`` is cut before that end game.  Basin hopping sets it from the incumbent
        (``solvers.hopping``, ``cutoff``).  A *trend tier* ``(F_max, κ, c)`` (``κ = inf``
        allowed) stops at the first iterate after the fourth whose objective less ``c``
        times the largest decrease of the last three iterations is above ``F_max``
        (:func:`cutoff_stops`): it extrapolates the decrease instead of trusting the residual.
        The residual is a poor guide at 20 x 20: replayed on 112 ball hops at the floor
        solved to their end (``meetingtime bench cutoff --rules``), the
        tiers ``((1e-4, 1e-3), (1e-5, 1e-5))`` of the incumbent cut 2 of 8 improvements,
        ``(0, inf, 10)`` none.
    hessian_time_limit : float, optional
        Seconds one exact Hessian may take (with ``time_limit``, the time left at most);
        where its ``m`` solves would take longer (estimated from the first few,
        :meth:`PursuerProblem.hessian`) it gives way to a BFGS update, like a failed
        one.  The structured path takes about 20 s at ``n = 400``; an iterate without it
        (seen at 20 x 20) needed ``m = 1920``
        GMRES solves there, over 10 minutes, and overran the run's time limit.
        ``None``: no limit.
    initial_model : {"identity", "exact"}
        The first model of ``hessian="hybrid"`` or ``"bfgs"``: the scaled identity
        (gradient-like first steps, for a start far from any minimum) or the exact Hessian
        at ``x0`` made positive definite (for a start near one, e.g. a perturbation of a
        minimum, where the identity's first steps rebuild curvature its neighbourhood
        already has).  Not the hopping default: in an ad hoc comparison from ball-hop
        perturbations of a local minimum it took fewer iterations at 10 x 10 but was no
        faster at 20 x 20, where one exact Hessian costs about as much as the steps it
        saves.
    symmetry : meetingtime.symmetry.EdgeSymmetry, optional
        Search the subspace fixed by this symmetry of ``F`` only: the start is symmetrized,
        each QP is posed on the orbit variables ``z`` (``d = S dz``, :attr:`EdgeSymmetry.basis`;
        the equalities ``A_eq S dz = 0`` with their dependent rows dropped), and every trial
        point is symmetrized after the feasibility restoration.  The KKT test is the whole
        problem's (a first-order point of the restricted problem is one of the whole
        problem, :mod:`meetingtime.symmetry`).
    """
    timer = Timer()
    problem.reset_warm_starts()  # (a solve depends on its start, not on earlier ones)
    if hessian not in ("hybrid", "bfgs", "exact", "lbfgs"):
        raise InvalidOptionError(f"unknown hessian {hessian!r}; use 'hybrid', 'bfgs', "
                                 "'exact' or 'lbfgs'")
    if initial_model not in ("identity", "exact"):
        raise InvalidOptionError(f"unknown initial_model {initial_model!r}; use 'identity' "
                                 "or 'exact'")
    lbfgs = hessian == "lbfgs"
    name = "sqp-lbfgs" if lbfgs else NAME  # (the method's name in the result)
    qp_solver = qp_solver or default_qp_solver(hessian)
    if lbfgs:
        if symmetry is not None or record_qps:
            raise InvalidOptionError("hessian='lbfgs' solves the lifted QP of the whole "
                                     "problem: no symmetry subspace, no recorded QPs")
        if curvature_backoff not in ("auto", 1, 1.0):
            raise InvalidOptionError("hessian='lbfgs' rebuilds its model from the stored "
                                     "pairs: curvature_backoff must be 1 ('auto')")
        if initial_model != "identity":
            raise InvalidOptionError("hessian='lbfgs' keeps no dense model: initial_model "
                                     "must be 'identity'")
        curvature_backoff, reduce_qp, eliminate_row_sums = 1.0, False, False
        check_sparse_backend(qp_solver)
    c0 = EvalCounters(**vars(problem.counters))
    A, _ = problem.constraints()
    A = sp.csr_array(A)
    m = problem.m
    if symmetry is not None and np.shape(getattr(symmetry, "sigma", None)) != (m,):
        raise InvalidOptionError("symmetry must be an EdgeSymmetry of this problem "
                                 "(meetingtime.symmetry.landscape_symmetries)")
    if symmetry is not None and record_qps:
        raise InvalidOptionError("record_qps keeps the whole problem's QPs; with symmetry the "
                                 "QPs solved are the restricted ones: use one or the other")
    if curvature_backoff == "auto":
        curvature_backoff = 0.5 if get_backend(qp_solver).ACTIVE_SET else 1.0
    if isinstance(curvature_backoff, str) or not 0 < curvature_backoff <= 1:
        raise InvalidOptionError(f"curvature_backoff must be in (0, 1], not {curvature_backoff!r}")
    tiers = check_cutoff(cutoff)
    sub = None if symmetry is None else _Subspace(symmetry, A)
    x = restore_feasibility(problem, np.asarray(x0, float))
    if sub is not None:
        x = symmetry.symmetrize(x)
        reduce_qp = False
    f, g = problem.value_and_gradient(x)
    if not np.isfinite(f):
        return finish(problem, x, method=name, status="infinite_start", claimed=f, tol=tol,
                      iterations=0, counters0=c0, timer=timer, qp_solver=qp_solver,
                      start=start, message="the start has pairs that never meet")
    scale = max(1.0, float(np.abs(g).max()))
    if model not in ("eig", "face", "face-clip"):
        raise UnknownMethodError(f"unknown Hessian model {model!r}; use 'eig', 'face' or "
                                 "'face-clip'")
    A_dense = A.toarray() if model != "eig" else None
    if reduce_qp not in (True, False, "auto"):
        raise UnknownMethodError(f"reduce_qp must be True, False or 'auto', not {reduce_qp!r}")
    if reduce_qp == "auto":
        reduce_qp = m >= 100 and get_backend(qp_solver).ACTIVE_SET
    if eliminate_row_sums not in (True, False, "auto"):
        raise InvalidOptionError("eliminate_row_sums must be True, False or 'auto', not "
                                 f"{eliminate_row_sums!r}")
    if eliminate_row_sums == "auto":
        eliminate_row_sums = m >= 100 and getattr(get_backend(qp_solver),
                                                  "ELIMINATE_ROW_SUMS", False)
    if sub is not None:
        eliminate_row_sums = False

    def elim(x_):
        return (problem.rows, problem.n, x_) if eliminate_row_sums else None

    if hessian_time_limit is not None and (
            isinstance(hessian_time_limit, bool)
            or not isinstance(hessian_time_limit, int | float) or not hessian_time_limit > 0):
        raise InvalidOptionError(f"hessian_time_limit must be > 0 (or None), not "
                                 f"{hessian_time_limit!r}")

    def exact_model(x_):
        limit = hessian_time_limit if time_limit is None else \
            min(hessian_time_limit or np.inf, max(time_limit - timer.elapsed(), 0.0))
        H = problem.hessian(x_, time_limit=None if limit == np.inf else limit)
        if model in ("face", "face-clip"):
            return _face_model(H, A_dense, x_, 1e-8 * scale, flip=model == "face")
        return _psd(H, 1e-8 * scale)

    start_events = []
    if lbfgs:
        B = LBFGSModel(m, scale, memory)
    elif hessian in ("bfgs", "hybrid") and initial_model == "identity":
        B = np.eye(m) * scale
    else:
        try:
            B = exact_model(x)
        except SolverError as exc:  # (too slow here, or its solves failed): the identity
            B = np.eye(m) * scale
            start_events.append({"iter": 0, "event": f"exact Hessian failed: {exc}"})
    n_acc, newton, n_round = 0, hessian == "exact", 0
    history, qps = start_events, []
    qp_solves = qp_failures = reduced_rounds = backoffs = 0
    status, kkt, d_prev, duals, last_step = "max_iter", np.inf, None, None, np.inf
    bound_mult = None
    it, t_iter, last_iter = 0, timer.elapsed(), 0.0
    zeros = np.zeros(A.shape[0])
    trail: list[float] = []  # the objective at the start of every iteration (trend tiers)
    for it in range(1, max_iter + 1):
        now = timer.elapsed()
        if it > 1:
            last_iter, t_iter = now - t_iter, now
        # the cheap estimate (QP duals) first; the exact one (an LP) when it may matter
        kkt = problem.kkt_residual(x, g, multipliers=duals, solve_lp=False)
        # (the periodic test guards against backends whose duals are poor; the QP has no
        # redundant bounds, so good duals are the problem's multipliers)
        if kkt > tol and ((it % 10 == 0 and kkt <= 1e4 * tol) or last_step < 1e-4
                          or (kkt <= 1e3 * tol and it % 2 == 0)):
            # our iterates' zeros are exact (active-set QP steps): one free-set threshold;
            # finish() checks the result independently with both
            kkt = problem.kkt_residual(x, g, multipliers=duals, free_tols=(1e-9,),
                                       accept_below=tol)
        if kkt <= tol:
            status = "converged"
            break
        trail.append(f)
        if tiers and cutoff_stops(tiers, f, kkt, trail):
            status = "cutoff"  # (its minimum is, most likely, above f_max)
            break
        if time_limit is not None and timer.elapsed() + last_iter > time_limit:
            status = "time_limit"  # (an iteration like the last one would end too late)
            break
        if radius < 1e-14:
            status = "radius_collapsed"
            break
        # no upper bound 1 - x: implied by the row sums and x + d >= 0, and a redundant
        # active bound would make the QP's equality duals useless as KKT multipliers
        lb, ub = np.maximum(-x, -radius), np.full(m, radius)
        if record_qps:
            qps.append({"H": B.copy(), "q": g.copy(), "A": A.copy(), "b": zeros,
                        "lb": lb, "ub": ub, "x": x.copy(), "var_row": problem.rows,
                        "row_sums": problem.n})
        qp_limit = qp_time_limit if time_limit is None else max(
            1e-3, min(qp_time_limit or np.inf, time_limit - timer.elapsed()))
        qp_kw = {"eps_abs": qp_eps, "time_limit": qp_limit,
                 "initvals": None if d_prev is None else np.clip(d_prev, lb, ub)}
        fixed = None
        if reduce_qp and bound_mult is not None:
            # at zero where the last QP's bound multiplier (its model term B d included)
            # held the variable at its bound: likely to stay (the step that zeroed a
            # variable has it active with a positive multiplier)
            fixed = (x == 0) & (bound_mult > 0)
        if lbfgs:
            res = lifted_qp(B, g, A, lb, ub, qp_solver, **qp_kw)
        elif sub is not None:
            res = sub.solve(B, g, lb, ub, qp_solver, **qp_kw)
        elif fixed is not None and fixed.any():
            res, rounds = _reduced_qp(B, g, A, lb, ub, fixed, qp_solver, eliminate=elim(x),
                                      **qp_kw)
            reduced_rounds += rounds
        else:
            res = _step_qp(B, g, A, lb, ub, qp_solver, elim(x), **qp_kw)
        timer.qp += res.seconds
        qp_solves += 1
        if not res.found:
            qp_failures += 1
            radius *= 0.25
            history.append({"iter": it, "f": f, "kkt": kkt, "radius": radius,
                            "event": f"qp failed: {res.error}"})
            if qp_failures >= 20 and qp_failures > qp_solves // 2:
                status = "qp_failed"
                break
            continue
        d = np.clip(res.x, lb, ub)
        duals = None if res.y is None else [res.y]
        # the QP's bound multipliers w = g + B d - A^T y (our sign; > 0 at an active
        # lower bound): the next QP's prediction of the variables that stay at zero
        bound_mult = g + B @ d - A.T @ res.y if reduce_qp and res.y is not None else None
        # the QP's equality duals are multipliers *at x* (g + B d - A^T y - z = 0): when
        # the step is vanishing they certify x itself, one evaluation and no LP earlier
        if duals is not None:
            kkt_here = problem.kkt_residual(x, g, multipliers=duals, solve_lp=False)
            if kkt_here <= tol:
                kkt, status = kkt_here, "converged"
                break
        pred = -(g @ d + 0.5 * d @ (B @ d))
        x_t = restore_feasibility(problem, x + d)
        if sub is not None:
            x_t = symmetry.symmetrize(x_t)
        s = x_t - x
        rounding = pred <= 1e-15 * max(1.0, abs(f))
        if not np.any(s) or (rounding and n_round >= rounding_steps):
            status = "no_progress"
            break
        try:
            f_t = problem.objective(x_t)
        except SolverError as exc:  # (the core's iterative solve failed at this point)
            f_t, eval_error = np.inf, str(exc)
        else:
            eval_error = ""
        if rounding:
            # the model's decrease is below what F resolves: accept a step that does not
            # measurably increase F and let the KKT residual judge (at most
            # ``rounding_steps`` such steps in a row)
            n_round += 1
            rho = 1.0 if np.isfinite(f_t) and f_t <= f + 1e-14 * max(1.0, abs(f)) \
                else -np.inf
        else:
            n_round = 0
            rho = (f - f_t) / pred if np.isfinite(f_t) else -np.inf
        step = last_step = float(np.abs(s).max())
        accepted = rho > 1e-4
        if accepted:
            try:
                f_t, g_t = problem.value_and_gradient(x_t)
            except SolverError as exc:
                accepted, eval_error = False, str(exc)
        if eval_error:  # rejected like a point that never meets: the region shrinks
            rho = -np.inf
            history.append({"iter": it, "event": f"evaluation failed: {eval_error[:200]}"})
        if accepted:
            n_acc += 1
            if hessian == "hybrid" and not newton and (
                    f - f_t < newton_switch * abs(f) or kkt < newton_switch):
                newton = True
                history.append({"iter": it, "event": "newton: exact Hessian at every step"})
            if lbfgs:
                B.update(s, g_t - g)
            elif newton or (hessian == "hybrid" and n_acc % refresh == 0):
                try:
                    B = exact_model(x_t)
                except SolverError as exc:  # (its batched solves failed): a BFGS step
                    B = _bfgs_update(B, s, g_t - g)
                    history.append({"iter": it, "event": f"exact Hessian failed: {exc}"})
            else:
                B = _bfgs_update(B, s, g_t - g)
            x, f, g, d_prev = x_t, f_t, g_t, d
            if rho > 1.5 and step < 0.8 * radius and curvature_backoff < 1:
                B = curvature_backoff * B  # the model over-estimated the curvature
                backoffs += 1
        if rho < 0.25:
            radius = 0.25 * step
        elif rho > 0.75 and step > 0.8 * radius:
            radius = min(2 * radius, 1.0)
        history.append({"iter": it, "f": f, "kkt": kkt, "radius": radius, "step": step,
                        "rho": rho if np.isfinite(rho) else None, "accepted": accepted,
                        "qp_seconds": res.seconds})
        if callback is not None:
            callback(x, f)
    if status in ("no_progress", "radius_collapsed", "max_iter", "time_limit") and \
            problem.kkt_residual(x, g, multipliers=duals) <= tol:
        status = "converged"  # the exact first-order test passes where the cheap one did not
    return finish(problem, x, method=name, status=status, claimed=f, tol=tol, iterations=it,
                  counters0=c0, timer=timer, qp_solves=qp_solves, qp_failures=qp_failures,
                  qp_solver=qp_solver, start=start, history=history, multipliers=duals,
                  extras={"reduced_qp_rounds": reduced_rounds, "curvature_backoffs": backoffs,
                          **({"qps": qps} if record_qps else {})})
