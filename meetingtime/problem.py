"""Problem 1 of the paper as data: the pursuer-design problem over edge variables.

    minimise   F(P_p) = (π_e ⊗ π_p)^T vec(M(P_p, P_e))
    subject to P_p 1 = 1,  π_p^T P_p = π_p^T,  P_p >= 0 on the edges, 0 off them.

The variables ``x`` are the entries of ``P_p`` on the edges of the graph (self-loops
included), in row-major order of ``np.nonzero(adjacency)``.  The ``2n`` equality
constraints are linearly dependent (``π_p``-weighted row sums equal the sum of the
stationarity equations), so the last stationarity row is left out: ``A_eq`` has ``2n - 1``
independent rows, for our methods and for every peer alike.

Defined in the core so that ``solvers/`` (which optimises it) and ``relaxations/``
(which bounds it) share the very same object.
"""

from __future__ import annotations

import time
from contextlib import contextmanager
from dataclasses import dataclass, field

import numpy as np
import scipy.sparse as sp

from .chains import chain_structure, check_distribution, validate_chain
from .errors import (
    DimensionMismatchError,
    InvalidChainError,
    InvalidDistributionError,
    InvalidOptionError,
    MeetingTimeError,
    MemoryBudgetError,
    SolverError,
)
from .finiteness import finite_pairs
from .graphs import as_adjacency
from .linsolve.stein import evader_kernel, spectral_basis
from .meeting import (
    AUTO_SPARSE_FALLBACK_N,
    MeetingTimes,
    _hvp,
    _value_and_grad,
    _weighted_sum,
    meeting_system,
    solve_meeting_times,
)

__all__ = ["EvalCounters", "PursuerProblem", "Verification", "balance_flows"]

KERNEL_MIN_N = 100  # smallest n whose evaluations use the evader kernel (eval_kernel)


@dataclass
class EvalCounters:
    """How often the problem was evaluated and how long it took (seconds)."""

    f: int = 0
    grad: int = 0
    hvp: int = 0
    seconds: float = 0.0

    @contextmanager
    def timing(self):
        """Add the block's wall time to ``seconds``, also when it raises (a failed
        evaluation is evaluation time, not the optimizer's overhead)."""
        t = time.perf_counter()
        try:
            yield
        finally:
            self.seconds += time.perf_counter() - t


@dataclass(frozen=True)
class Verification:
    """An independent check of a pursuer chain.

    ``feasible`` is true when every residual is within ``tol``; ``objective`` is
    ``π_p^T M π_e`` recomputed from the meeting times of the cleaned chain
    (:func:`meetingtime.meeting_times` with ``method``, by default ``"sparse"`` for
    n <= 60, else ``"krylov"``: not necessarily the optimizer's own evaluator).
    """

    feasible: bool
    objective: float
    residuals: dict
    tol: float
    message: str = ""


@dataclass
class PursuerProblem:
    """The pursuer-design problem on a graph against a fixed evader.

    Parameters
    ----------
    adjacency : array_like
        Graph (self-loops added).
    P_e : array_like
        Evader chain on the graph (``np.eye(n)``: the stationary / fast-evader problem).
    pi_e : array_like
        Evader distribution (stationary for ``P_e``).
    pi_p : array_like
        Required stationary distribution of the pursuer.
    method : str
        Meeting-time method used for evaluations (``"auto"``).
    name : str
        Label for reports.
    strict : bool
        Evaluate feasible points only (default).  ``False`` lets peers that step outside
        the polytope (interior-point, trust-constr) evaluate any nonnegative ``x``; the
        rows need not sum to 1.
    eval_rtol : float
        Relative residual to which the iterative (``"krylov"``) evaluations of
        :meth:`objective`, :meth:`gradient` and :meth:`hvp` solve the meeting-time and
        adjoint systems (direct methods are exact to rounding).  ``1e-10`` by default:
        ``F`` and ``∇F`` to about that relative accuracy, ample for KKT tolerances down
        to 1e-8, and less time per 20 x 20 local solve than the solver's own ``1e-12``
        (the evaluation-tolerance A/B of the results index).  :meth:`verify` recomputes
        the objective with the core evaluator at its own default, whatever this is.
    eval_kernel : bool
        From ``n = KERNEL_MIN_N`` up, precondition the capacitance GMRES of the
        evaluations by each pursuer's approximate capacitance matrix, built from the
        evader's low-rank :class:`~meetingtime.linsolve.stein.EvaderKernel` (computed once
        per problem); ``False``: preconditioned only by an earlier exact Hessian's
        capacitance LU, if there is one.  The answers agree to the solve tolerance
        either way.
    """

    adjacency: np.ndarray
    P_e: np.ndarray
    pi_e: np.ndarray
    pi_p: np.ndarray
    method: str = "auto"
    name: str = ""
    strict: bool = True
    eval_rtol: float = 1e-10
    eval_kernel: bool = True
    counters: EvalCounters = field(default_factory=EvalCounters, repr=False)

    def __post_init__(self):
        if isinstance(self.eval_rtol, bool) or not isinstance(self.eval_rtol, (int, float)) \
                or not 0.0 < self.eval_rtol < 1.0:
            raise InvalidOptionError(
                f"eval_rtol must be a number in (0, 1), got {self.eval_rtol!r}")
        if not isinstance(self.eval_kernel, (bool, np.bool_)):
            raise InvalidOptionError(f"eval_kernel must be True or False, got {self.eval_kernel!r}")
        self.adjacency = as_adjacency(self.adjacency)
        n = self.adjacency.shape[0]
        P_e = validate_chain(self.P_e, self.adjacency, name="P_e")
        self.P_e = P_e.toarray() if sp.issparse(P_e) else np.asarray(P_e)  # n x n, checked
        self.pi_e = check_distribution(self.pi_e, self.P_e, name="pi_e")
        self.pi_p = check_distribution(self.pi_p, name="pi_p")
        if self.pi_p.shape[0] != n:
            raise DimensionMismatchError("pi_p and the graph have different sizes")
        self.rows, self.cols = np.nonzero(self.adjacency)
        self._W = np.outer(self.pi_p, self.pi_e)
        self._basis_e = spectral_basis(self.P_e) if n > 10 else None
        # evader_kernel(self._basis_e), built on first use (False: it does not apply)
        self._kernel_e = None
        self._cache: tuple | None = None
        self._finite_cache: tuple | None = None
        self._all_finite_support: np.ndarray | None = None  # a support known to meet surely
        self._structure_e = None  # chain_structure(P_e), computed on first use
        self._constraints: tuple | None = None
        # the bordered capacitance LU of the last exact Hessian's chain: a preconditioner
        # for the capacitance GMRES of later evaluations (KrylovSystem)
        self._cap_pre = None
        self._lam0: np.ndarray | None = None  # the last adjoint solution (a warm start)

    def reset_warm_starts(self) -> None:
        """Forget the iterative evaluations' warm starts: the last meeting times and adjoint
        (GMRES's initial guesses) and the last exact Hessian's capacitance LU (a
        preconditioner).  They change an evaluation only within its tolerance
        (``eval_rtol``), but an optimizer's path amplifies such differences: on the 20 x 20
        floor, one transplant's solve ended at three different minima after three different
        earlier solves on the same problem.  Every local method of ``solvers`` calls this
        first, so that a solve is a function of its start and options alone; what depends on
        the problem only (the evader's basis and kernel, the finiteness structure) is
        kept."""
        self._cache = None
        self._lam0 = None
        self._cap_pre = None

    @contextmanager
    def allowing_infeasible(self):
        """Within the block, evaluate any nonnegative ``x`` (``strict = False``)."""
        old, self.strict = self.strict, False
        try:
            yield self
        finally:
            self.strict = old

    # --- sizes and maps ------------------------------------------------------------------
    @property
    def n(self) -> int:
        return self.adjacency.shape[0]

    @property
    def m(self) -> int:
        """Number of edge variables."""
        return self.rows.size

    def to_matrix(self, x: np.ndarray) -> np.ndarray:
        """``P_p`` with ``x`` on the edges."""
        P = np.zeros((self.n, self.n))
        P[self.rows, self.cols] = x
        return P

    def from_matrix(self, P) -> np.ndarray:
        """Edge variables of a chain (entries off the graph must be zero)."""
        P = np.asarray(P.toarray() if sp.issparse(P) else P, dtype=float)
        if P.shape != (self.n, self.n):
            raise DimensionMismatchError(f"chain has shape {P.shape}, expected {(self.n,) * 2}")
        off = np.abs(np.where(self.adjacency, 0.0, P)).max()
        if off > 1e-12:
            raise InvalidChainError(f"chain has mass {off:.3g} on a pair that is not an edge")
        return P[self.rows, self.cols].copy()

    # --- constraints ---------------------------------------------------------------------
    def constraints(self) -> tuple[sp.csr_array, np.ndarray]:
        """``(A_eq, b_eq)``: ``n`` row sums then ``n - 1`` stationarity equations (the last,
        dependent one left out); bounds are ``0 <= x <= 1``."""
        A, b, _ = self._constraint_matrices()
        return A.copy(), b.copy()

    def _constraint_matrices(self) -> tuple[sp.csr_array, np.ndarray, sp.csr_array]:
        """``(A_eq, b_eq, A_eq^T)``, built once (fixed by the problem; not to be modified)."""
        if self._constraints is None:
            n, m, r, c = self.n, self.m, self.rows, self.cols
            rows_sum = sp.csr_array((np.ones(m), (r, np.arange(m))), shape=(n, m))
            stat = sp.csr_array((self.pi_p[r], (c, np.arange(m))), shape=(n, m))
            A = sp.vstack([rows_sum, stat[: n - 1]], format="csr")
            b = np.concatenate([np.ones(n), self.pi_p[: n - 1]])
            self._constraints = (A, b, A.T.tocsr())
        return self._constraints

    def feasibility(self, x: np.ndarray) -> dict:
        """Residuals of the *full* constraint set (both equality blocks, all ``n`` rows)."""
        P = self.to_matrix(x)
        return {
            "row_sum": float(np.abs(P.sum(1) - 1).max()),
            "stationarity": float(np.abs(self.pi_p @ P - self.pi_p).max()),
            "negativity": float(max(0.0, -x.min())),
        }

    # --- objective and derivatives (with a one-point cache) ------------------------------
    def _solve(self, x: np.ndarray, need_grad: bool):
        if self._cache is not None and np.array_equal(self._cache[0], x):
            if not need_grad or self._cache[2] is not None:
                return self._cache
            mt = self._cache[1]  # the forward solve is done: the adjoint solve only
            try:
                value, G, Lam = _value_and_grad(mt, self.P_e, self._W, self._lam0)
            except SolverError:
                pass  # recompute from scratch below (with the fallback)
            else:
                self._cache = (self._cache[0], mt, G, Lam, value)
                return self._cache
        P = self.to_matrix(x)
        x0 = self._cache[1].M if self._cache is not None and self._cache[1] is not None \
            else None
        # the last adjoint warm-starts the next (the last one computed, kept across
        # objective-only evaluations of a line search)
        if self._cache is not None and self._cache[3] is not None:
            self._lam0 = self._cache[3]
        opts = {"basis_e": self._basis_e} if self._basis_e is not None else {}
        opts["rtol"] = self.eval_rtol  # (ignored by the direct methods)
        if self._cap_pre is not None:
            opts["capacitance_preconditioner"] = self._cap_pre
        kernel = self._evader_kernel()
        if kernel is not None:
            opts["kernel_e"] = kernel
        if not np.all(np.isfinite(x)):
            raise MeetingTimeError("x has NaN or infinite entries")
        if not np.all(x >= -1e-12):
            raise MeetingTimeError("x has negative entries; evaluate nonnegative points only")
        P = np.clip(P, 0.0, None)
        finite = self._finite(P)
        if (~finite & (self._W > 0)).any():  # F = inf: decided by graph search, no solve
            nan = np.full((self.n, self.n), np.nan)
            self._cache = (x.copy(), None, nan, None, np.inf)
            return self._cache
        try:
            self._cache = self._evaluate(P, x, x0, finite, opts, self.method, need_grad)
        except SolverError:
            if self.strict or self.n > 150:
                raise
            # an infeasible iterate (rows not summing to 1) defeats the fast path: direct LU
            self._cache = self._evaluate(P, x, None, finite, {}, "sparse", need_grad)
        return self._cache

    def _evader_kernel(self):
        """The evader's :class:`~meetingtime.linsolve.stein.EvaderKernel` (``None`` below
        ``KERNEL_MIN_N``, with ``eval_kernel=False``, or where it does not apply)."""
        if not self.eval_kernel or self.n < KERNEL_MIN_N or self._basis_e is None:
            return None
        if self._kernel_e is None:
            self._kernel_e = evader_kernel(self._basis_e) or False
        return self._kernel_e or None

    def _finite(self, P: np.ndarray) -> np.ndarray:
        """:func:`finite_pairs` depends on the supports only: reuse it while the pursuer's
        support is unchanged (most iterates of an optimizer).  Finiteness of *every* pair
        is monotone in the support — if every pair can reach the diagonal, it still can
        when edges are added — so a superset of a support known to be all-finite needs no
        graph search either."""
        support = P > 0
        key = np.packbits(support).tobytes()
        if self._finite_cache is not None and self._finite_cache[0] == key:
            return self._finite_cache[1]
        known = self._all_finite_support
        if known is not None and np.all(support >= known):
            finite = np.ones((self.n, self.n), dtype=bool)
        else:
            if self._structure_e is None:
                self._structure_e = chain_structure(self.P_e)
            finite = finite_pairs(P, self.P_e, structure_e=self._structure_e)
            if finite.all() and (known is None or support.sum() < known.sum()):
                self._all_finite_support = support
        self._finite_cache = (key, finite)
        return finite

    def _evaluate(self, P, x, x0, finite, opts, method, need_grad):
        mt = solve_meeting_times(P, self.P_e, method, x0=x0, stochastic=self.strict,
                                 finite=finite, **opts)
        if need_grad:
            lam0 = self._lam0 if x0 is not None else None
            value, G, Lam = _value_and_grad(mt, self.P_e, self._W, lam0)
            return (x.copy(), mt, G, Lam, value)
        return (x.copy(), mt, None, None, _weighted_sum(self._W, mt.M))

    def objective(self, x: np.ndarray) -> float:
        """``F(x)``; ``inf`` if a pair of positive weight never meets."""
        self.counters.f += 1
        with self.counters.timing():
            return self._solve(np.asarray(x, float), need_grad=False)[4]

    def value_and_gradient(self, x: np.ndarray) -> tuple[float, np.ndarray]:
        """``F(x)`` and ``∇F(x)`` on the edges (adjoint method; NaN if ``F`` is infinite)."""
        self.counters.grad += 1
        with self.counters.timing():
            _, _, G, _, value = self._solve(np.asarray(x, float), need_grad=True)
        return value, G[self.rows, self.cols]

    def gradient(self, x: np.ndarray) -> np.ndarray:
        return self.value_and_gradient(x)[1]

    def hvp(self, x: np.ndarray, d: np.ndarray) -> np.ndarray:
        """Exact Hessian-vector product ``∇²F(x) d`` on the edges (two more solves)."""
        self.counters.hvp += 1
        with self.counters.timing():
            _, mt, _, Lam, value = self._solve(np.asarray(x, float), need_grad=True)
            if not np.isfinite(value):
                raise MeetingTimeError("the Hessian is undefined where F is infinite")
            H = _hvp(mt, self.P_e, Lam, self.to_matrix(d))
        return H[self.rows, self.cols]

    def hessian(self, x: np.ndarray, chunk: int | None = None,
                structured: bool = True, time_limit: float | None = None) -> np.ndarray:
        """The full ``m x m`` Hessian on the edges, with ``m`` forward solves only.

        From the HVP formulas (NOTES.md) the Hessian's bilinear form is
        ``H[D1, D2] = <U(D1), Ṁ(D2)> + <U(D2), Ṁ(D1)>`` with ``U(D) = offdiag(D^T Λ P_e)``
        and ``L(Ṁ(D)) = D X~ P_e^T``.  For ``D = E_cd`` the right-hand side is the rank-one
        ``e_c (X~ P_e^T)[d, :]``, and column ``cd`` of the first term is
        ``(Λ P_e offdiag(Ṁ(E_cd))^T)[a, b]`` over the edges ``ab``.  The ``m`` solves share
        one factorisation (``MeetingSystem.solve_many``); on the Krylov capacitance path the
        ``m`` rank-one solves are never formed (:meth:`KrylovSystem.rank_one_contractions`,
        ``O(n^4)`` in all; ``structured=False`` forces the ``m`` solves).

        ``time_limit`` (seconds) bounds the ``m`` solves where there is no structured path
        (an iterate where :attr:`KrylovSystem.has_rank_one_contractions` is false):
        their time is estimated from the first few and, as soon as the estimate exceeds
        the limit, :class:`SolverError` is raised instead of solving on (seen at
        ``n = 400``: ``m = 1920`` preconditioned GMRES solves, over 10 minutes, where the
        structured path takes about 20 s).
        """
        with self.counters.timing():
            H1 = self._hessian_first_term(np.asarray(x, float), chunk, structured,
                                          time_limit)
        return H1 + H1.T

    def _hessian_first_term(self, x: np.ndarray, chunk: int | None,
                            structured: bool, time_limit: float | None = None) -> np.ndarray:
        """``H1`` of :meth:`hessian` (``∇²F = H1 + H1^T``)."""
        _, mt, _, Lam, value = self._solve(np.asarray(x, float), need_grad=True)
        if not np.isfinite(value):
            raise MeetingTimeError("the Hessian is undefined where F is infinite")
        n, m, r, c = self.n, self.m, self.rows, self.cols
        Xt = np.where(mt.finite, mt.M, 0.0)
        np.fill_diagonal(Xt, 0.0)
        R = Xt @ self.P_e.T  # row d: (X~ P_e^T)[d, :]
        T = Lam @ self.P_e
        if structured and getattr(mt.system, "has_rank_one_contractions", False):
            # no solves: the rank-one right-hand sides contracted in spectral coordinates
            H1 = mt.system.rank_one_contractions(R, T, r, c)
            self._cap_pre = getattr(mt.system, "_cap_lu", None)
            self.counters.hvp += m
            return H1
        system = mt.system
        if system.method == "krylov" and n <= AUTO_SPARSE_FALLBACK_N and \
                not getattr(system, "has_rank_one_contractions", False):
            # no structured path (an infeasible iterate, e.g. IPOPT's interior points):
            # m preconditioned GMRES solves can take minutes; one sparse LU serves all m
            system = meeting_system(self.to_matrix(x), self.P_e, "sparse", stochastic=False,
                                    finite=mt.finite)
        H1 = np.empty((m, m))
        chunk = chunk or max(8, min(256, int(2e7 // (n * n))))
        # with a limit, the first few solves alone: they estimate the time of all m
        starts = list(range(0, m, chunk)) if time_limit is None else \
            [0, *range(min(chunk, 4), m, chunk)]
        t0 = time.perf_counter()
        for k, s in enumerate(starts):
            if time_limit is not None and s > 0:
                estimate = (time.perf_counter() - t0) * m / s
                if estimate > time_limit:
                    raise SolverError(
                        f"the exact Hessian needs about {estimate:.0f} s here ({m} solves on "
                        f"the {system.method} system, no structured path), more than its "
                        f"limit of {time_limit:.0f} s")
            idx = np.arange(s, starts[k + 1] if k + 1 < len(starts) else m)
            Cs = np.zeros((idx.size, n, n))
            Cs[np.arange(idx.size), r[idx], :] = R[c[idx]]
            Cs *= mt.finite[None]
            Md = system.solve_many(Cs)
            Md[:, np.arange(n), np.arange(n)] = 0.0
            Md *= mt.finite[None]
            # (T offdiag(Ṁ_k)^T)[a, b] = Σ_h T[a, h] Ṁ_k[b, h]: one GEMM over the stack
            H1[:, idx] = (Md.reshape(-1, n) @ T.T).reshape(idx.size, n, n)[:, c, r].T
        self.counters.hvp += m
        return H1

    def meeting_times(self, x: np.ndarray) -> MeetingTimes:
        """The meeting times at ``x`` (with the system that produced them)."""
        mt = self._solve(np.asarray(x, float), need_grad=False)[1]
        if mt is None:  # infinite F was decided without a solve; solve now
            mt = solve_meeting_times(self.to_matrix(x), self.P_e, self.method,
                                     stochastic=self.strict)
        return mt

    # --- optimality and verification -----------------------------------------------------
    def kkt_residual(self, x: np.ndarray, g: np.ndarray | None = None,
                     multipliers=None, solve_lp: bool = True,
                     free_tols: tuple[float, ...] = (1e-9, 1e-6),
                     accept_below: float | None = None) -> float:
        """Scaled first-order residual over the polytope, independent of any solver's claim.

        For multipliers ``λ`` of ``A_eq`` and ``r = ∇F - A_eq^T λ`` the KKT conditions of
        ``min F s.t. A_eq x = b, x >= 0`` are ``x >= 0, r >= 0, x ⊙ r = 0``; their natural
        residual ``max_i |min(x_i, r_i / s)|`` with ``s = max(1, ||∇F||_∞)`` needs no
        active-set threshold.  ``λ`` minimises the violation itself (a small LP, with free
        variables ``x_i > 1e-9`` or ``x_i > 1e-6``, the better of the two); any
        ``multipliers`` given (e.g. a QP's equality duals) are tried as further candidates
        only.  Primal feasibility residuals are included: at any point the residual is at
        least each constraint's violation (row sums, stationarity of ``π_p``, signs).
        ``solve_lp=False`` skips the LP
        and uses the given multipliers only, or the least-squares multipliers of the free
        set if none are given (a cheap upper bound, for inner loops); ``free_tols`` are the
        free-set thresholds tried (one LP each).  ``accept_below``
        (for an optimizer's stopping test): first try the cheap candidates (the given
        multipliers and the least-squares multipliers of the free set
        ``x_i > free_tols[0]``) and skip the LPs if one of them already certifies a
        residual below it (any ``λ`` gives an upper bound).
        """
        x = np.asarray(x, float)
        if g is None:
            # defined at any point: an infeasible one is evaluated as it is (rows need not
            # sum to 1; negative entries clipped for the gradient, and counted by the
            # natural residual, |min(x_i, r_i)| >= |x_i|), its violations added below
            with self.allowing_infeasible():
                value, g = self.value_and_gradient(np.maximum(x, 0.0))
            if not np.isfinite(value):
                return np.inf
        At = self._constraint_matrices()[2]
        scale = max(1.0, float(np.abs(g).max()))
        gs = g / scale

        def natural(lam):
            return float(np.abs(np.minimum(x, gs - At @ lam)).max())

        given = [] if multipliers is None else [np.asarray(c, float) / scale
                                                 for c in multipliers]
        if accept_below is not None and solve_lp:
            cheap = [*given, self._least_squares_multipliers(At, gs, x, free_tols[0])]
            best = max(min(natural(lam) for lam in cheap), max(self.feasibility(x).values()))
            if best <= accept_below:
                return best
        # two free-set thresholds: exact zeros (active-set solvers) and interior-point
        # iterates whose "zeros" are small positive numbers
        if solve_lp:
            cands = [self._violation_minimising_multipliers(At, gs, x, t) for t in free_tols]
        elif not given:  # the cheap bound with no candidates: least-squares multipliers
            cands = [self._least_squares_multipliers(At, gs, x, free_tols[0])]
        else:
            cands = []
        cands.extend(given)
        best = min(natural(lam) for lam in cands)
        return max(best, max(self.feasibility(x).values()))

    @staticmethod
    def _least_squares_multipliers(At, g, x, free_tol: float = 1e-9,
                                   dense_max: int = 200_000, delta: float = 1e-12
                                   ) -> np.ndarray:
        """``λ = argmin ||(g - A^T λ)_F||_2`` over the free set ``F = {x_i > free_tol}``
        (where the reduced gradient must vanish).

        Dense ``lstsq`` up to ``dense_max`` entries of ``A_F``; above, the regularised
        augmented system ``[[I, A_F], [A_F^T, -δ I]] [r; λ] = [g_F; 0]`` by sparse LU
        (quasi-definite, so nonsingular although ``A_F`` is rank-deficient near a minimum:
        each connected piece of the free edges that misses the dropped stationarity row
        adds a null vector), then two steps of iterative refinement on the unregularised
        system, which remove the ``O(δ / σ_min^2)`` bias.  LSQR if the normal equations
        ``A_F^T r = 0`` still do not hold to rounding.  (Any ``λ`` bounds the KKT residual
        from above; this one makes the bound tight.)"""
        free = np.flatnonzero(x > free_tol)
        AF = sp.csr_array(At)[free]
        gF = g[free]
        m, k = AF.shape
        if m * k <= dense_max:
            return np.linalg.lstsq(AF.toarray(), gF, rcond=None)[0]
        from scipy.sparse.linalg import lsqr, splu

        K = sp.bmat([[sp.eye(m), AF], [AF.T, -delta * sp.eye(k)]], format="csc")
        try:
            with np.errstate(all="ignore"):
                lu = splu(K)
                z = lu.solve(np.concatenate([gF, np.zeros(k)]))
                for _ in range(2):
                    r, lam = z[:m], z[m:]
                    z = z + lu.solve(np.concatenate([gF - r - AF @ lam, -(AF.T @ r)]))
            lam = z[m:]
            scale = max(1.0, float(np.abs(gF).max()) * float(abs(AF).max()))
            if np.isfinite(lam).all() and np.abs(AF.T @ (gF - AF @ lam)).max() <= 1e-10 * scale:
                return lam
        except RuntimeError:  # a singular factorisation
            pass
        return lsqr(AF, gF, atol=1e-14, btol=1e-14, iter_lim=10 * k)[0]

    def _violation_minimising_multipliers(self, At, g, x, free_tol: float = 1e-9):
        """``λ`` minimising ``t`` subject to ``r = g - A^T λ >= -t`` everywhere and
        ``r <= t`` where ``x > free_tol``: a small sparse LP (``2n`` variables, HiGHS via
        :func:`scipy.optimize.linprog`)."""
        from scipy.optimize import linprog

        At = sp.csr_array(At)
        k = At.shape[1]
        free = np.flatnonzero(x > free_tol)
        ones = sp.csr_array(np.ones((x.size, 1)))
        A_ub = sp.vstack([sp.hstack([At, -ones]),                                  # -r <= t
                          sp.hstack([-At[free], -sp.csr_array(np.ones((free.size, 1)))])],
                         format="csr")                                             # r <= t
        b_ub = np.concatenate([g, -g[free]])
        c = np.zeros(k + 1)
        c[-1] = 1.0
        res = linprog(c, A_ub=A_ub, b_ub=b_ub, bounds=[(None, None)] * k + [(0, None)],
                      method="highs", options={"primal_feasibility_tolerance": 1e-10,
                                               "dual_feasibility_tolerance": 1e-10})
        return res.x[:k] if res.status == 0 else np.zeros(k)

    def verify(self, P, tol: float = 1e-8, method: str | None = None) -> Verification:
        """Recheck a returned chain: pattern, nonnegativity, row sums, stationarity of
        ``π_p`` (all ``2n`` equations), and the objective recomputed by the core evaluator."""
        try:
            Pm = np.asarray(P.toarray() if sp.issparse(P) else P, dtype=float)
        except (TypeError, ValueError) as exc:
            return Verification(False, np.nan, {}, tol, f"not a matrix: {exc}")
        if Pm.shape != (self.n, self.n) or not np.all(np.isfinite(Pm)):
            return Verification(False, np.nan, {}, tol, "wrong shape or non-finite entries")
        res = {
            "row_sum": float(np.abs(Pm.sum(1) - 1).max()),
            "stationarity": float(np.abs(self.pi_p @ Pm - self.pi_p).max()),
            "negativity": float(max(0.0, -Pm.min())),
            "off_graph": float(np.abs(Pm[~self.adjacency]).max()) if (~self.adjacency).any()
            else 0.0,
        }
        feasible = all(v <= tol for v in res.values())
        if method is None:
            method = "sparse" if self.n <= 60 else "krylov"
        Pc = np.where(self.adjacency, np.clip(Pm, 0, None), 0.0)
        mass = Pc.sum(1, keepdims=True)
        if (mass <= 0).any():
            return Verification(False, np.nan, res, tol, "a row has no mass on the graph")
        Pc /= mass
        try:  # F = pi_p^T M pi_e with the problem's weights, stationary for Pc or not
            obj = _weighted_sum(self._W, solve_meeting_times(Pc, self.P_e, method).M)
        except (SolverError, MemoryBudgetError) as exc:  # the chain itself is valid
            return Verification(False, np.nan, res, tol, str(exc))
        msg = "" if feasible else "infeasible: " + ", ".join(
            f"{k} {v:.1e}" for k, v in res.items() if v > tol)
        return Verification(feasible, float(obj), res, tol, msg)

    def random_feasible(self, seed: int, spread: float = 4.0) -> np.ndarray:
        """A random feasible point: random positive edge weights (``U(0,1)^spread``) scaled
        to row and column sums ``π_p`` (:func:`balance_flows`; so ``π_p`` is stationary)."""
        rng = np.random.default_rng(seed)
        W = np.where(self.adjacency, rng.random((self.n, self.n)) ** spread + 1e-3, 0.0)
        F = balance_flows(W, self.pi_p)
        return self.from_matrix(F / self.pi_p[:, None])


def balance_flows(W: np.ndarray, pi: np.ndarray, tol: float = 1e-15,
                  max_iter: int = 100_000) -> np.ndarray:
    """``diag(u) W diag(v)`` with row and column sums ``pi``: the flows ``F = Π P`` of a
    chain with stationary ``pi`` on the support of a nonnegative ``W``.

    The scaling is the minimiser of the convex dual

        φ(a, b) = Σ_ij W_ij exp(a_i + b_j) - π^T a - π^T b,   u = exp(a), v = exp(b),

    found by Newton's method on the sparse support (:func:`_balance_newton`; its Hessian
    ``[[diag(F 1), F], [F^T, diag(F^T 1)]]`` is a bipartite graph's, solved by sparse LU,
    a few steps where Sinkhorn–Knopp takes thousands on a grid) and, where Newton does not
    converge (no balancing on this support, not even in the limit), by Sinkhorn–Knopp for
    at most ``max_iter`` steps.  Column sums are exact on return; the row sums are
    within ``tol`` (relative), or at rounding level (``tol`` may lie below what floating
    point attains: for Newton below ``ROUNDING_FLOOR`` and no longer falling, for
    Sinkhorn below ``1e-13`` and no longer decreasing).

    Raises
    ------
    DimensionMismatchError
        If ``W`` is not ``n x n`` for the ``n`` entries of ``pi``.
    InvalidChainError
        If ``W`` has a negative or non-finite entry, or a row or column with no positive one.
    InvalidDistributionError
        If ``pi`` has an entry that is not positive and finite (a zero row sum cannot be
        scaled to).
    """
    W = np.asarray(W, dtype=float)
    pi = np.asarray(pi, dtype=float)
    n = pi.size
    if pi.ndim != 1 or W.shape != (n, n):
        raise DimensionMismatchError(f"balance_flows: W has shape {W.shape}, pi {pi.shape}; "
                                     f"W must be n x n for the n entries of pi")
    if not (np.isfinite(pi).all() and (pi > 0).all()):
        raise InvalidDistributionError("balance_flows: pi must be positive and finite")
    if not np.isfinite(W).all() or (W < 0).any():
        raise InvalidChainError("balance_flows: W must be nonnegative and finite")
    support = W > 0
    if not (support.any(1).all() and support.any(0).all()):
        raise InvalidChainError("balance_flows: a row or column of W has no positive entry, "
                                "so its sum cannot be scaled to pi")
    F = _balance_newton(W, pi, tol)
    return F if F is not None else _balance_sinkhorn(W, pi, tol, max_iter)


def _balance_sinkhorn(W: np.ndarray, pi: np.ndarray, tol: float, max_iter: int) -> np.ndarray:
    """Sinkhorn–Knopp for :func:`balance_flows`: ``u = π / (W v)``, ``v = π / (W^T u)``;
    where the scalings run out of floating point (no balancing exists), the last finite
    pair."""
    u, v = np.ones_like(pi), np.ones_like(pi)
    prev = np.inf
    with np.errstate(over="ignore", invalid="ignore", divide="ignore", under="ignore"):
        for _ in range(max_iter):
            u_new = pi / (W @ v)
            v_new = pi / (W.T @ u_new)
            if not (np.isfinite(u_new).all() and np.isfinite(v_new).all()
                    and (u_new > 0).all() and (v_new > 0).all()):
                break
            u, v = u_new, v_new
            err = np.abs(u * (W @ v) / pi - 1).max()
            if err <= tol or (err <= 1e-13 and err >= prev):
                break
            prev = err
    return u[:, None] * W * v[None, :]


ROUNDING_FLOOR = 1e-12  # relative row-sum error that counts as rounding for Newton


def _balance_newton(W: np.ndarray, pi: np.ndarray, tol: float, max_steps: int = 100):
    """Newton's method with a backtracking (Armijo) line search on the dual ``φ`` of
    :func:`balance_flows`, the gauge ``b_{n-1}`` held fixed (``(a + t, b - t)`` leaves
    ``F`` unchanged).  ``None`` if the support or the iteration rules it out."""
    from scipy.sparse.linalg import splu

    n = pi.size  # (W and pi checked by balance_flows)
    r, c = np.nonzero(W)
    w = W[r, c]
    logpi = np.log(pi)
    delta = 1e-13 * float(pi.max())
    # the Hessian's pattern without the gauge's row and column: [[diag, F], [F^T, diag]]
    keep = c < n - 1
    diag = np.arange(2 * n - 1)
    ii = np.concatenate([diag, r[keep], n + c[keep]])
    jj = np.concatenate([diag, n + c[keep], r[keep]])
    H = sp.csc_matrix((np.arange(1.0, ii.size + 1), (ii, jj)), shape=(2 * n - 1,) * 2)
    order = H.data.astype(np.int64) - 1  # data entry k of the CSC form is entry order[k]

    def column_exact(a):  # the best b for a: a Sinkhorn half-step, in logs
        return logpi - np.log(np.bincount(c, w * np.exp(a[r]), minlength=n))

    def phi(a, b):
        return np.sum(w * np.exp(a[r] + b[c])) - pi @ a - pi @ b

    a = logpi - np.log(np.bincount(r, w, minlength=n))
    b = column_exact(a)
    best = (np.inf, a, b)

    def scaled(a, b):
        return np.exp(a)[:, None] * W * np.exp(b)[None, :]

    with np.errstate(over="ignore", invalid="ignore", divide="ignore"):
        for _ in range(max_steps):
            f = w * np.exp(a[r] + b[c])
            rows = np.bincount(r, f, minlength=n)
            err = np.abs(rows / pi - 1).max()  # b is column-exact here
            if not np.isfinite(err):
                return None
            if err <= tol:
                return scaled(a, b)
            # at rounding level: the step did not cut the best error by a tenth (Newton's
            # steps square it, or halve it on the way to a limit); the best iterate
            if err > 0.9 * best[0] and best[0] <= ROUNDING_FLOOR:
                return scaled(*best[1:])
            if err < best[0]:
                best = (err, a, b)
            cols = np.bincount(c, f, minlength=n)
            g = np.concatenate([rows - pi, cols - pi])[:-1]
            # δ on the diagonal: a support whose pieces are joined by vanishing flows (or
            # not at all) adds a gauge (a_P + t, b_P - t) per piece P; δ pins it down
            H.data = np.concatenate([rows + delta, cols[:-1] + delta, f[keep], f[keep]])[order]
            try:
                d = splu(H, permc_spec="MMD_AT_PLUS_A").solve(-g)
            except RuntimeError:  # singular
                return None
            if not np.all(np.isfinite(d)):
                return None
            d = np.append(d, 0.0)
            da, db = d[:n], d[n:]
            t, slope = 1.0, g @ d[:-1]  # -slope: the squared Newton decrement
            if -slope > 1e-8:  # damped steps; then full ones (φ's decrease nears rounding)
                phi0 = phi(a, b)
                while phi(a + t * da, b + t * db) > phi0 + 1e-4 * t * slope:
                    t /= 2
                    if t < 1e-12:
                        return None
            a = a + t * da
            b = column_exact(a)
    return scaled(*best[1:]) if best[0] <= ROUNDING_FLOOR else None
