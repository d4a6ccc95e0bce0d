"""Registry of QP backends for the SQP subproblems (one module per backend).

Every backend is driven through :func:`qpsolvers.solve_problem` with one uniform call,
:func:`solve_qp`; a module says whether the backend takes sparse matrices, whether it
uses a warm start (``initvals``), and how our tolerance and time-limit settings map onto
its own option names (after qpbenchmark's ``SolverSettings``), and whether it is an active-set
method with exact zeros and multipliers (``ACTIVE_SET``).
"""

from __future__ import annotations

import time
import warnings
from dataclasses import dataclass
from types import ModuleType

import numpy as np
import scipy.sparse as sp

from meetingtime import UnknownMethodError

from . import clarabel, cvxopt, daqp, ecos, highs, osqp, piqp, proxqp, qpalm, quadprog, scs

__all__ = ["QP_BACKENDS", "QPResult", "available_backends", "get_backend", "solve_qp"]

_MODULES: tuple[ModuleType, ...] = (osqp, clarabel, proxqp, piqp, daqp, quadprog, highs,
                                    cvxopt, scs, qpalm, ecos)
QP_BACKENDS: dict[str, ModuleType] = {m.NAME: m for m in _MODULES}


def available_backends() -> list[str]:
    """Registered backends that qpsolvers can import on this machine."""
    import qpsolvers

    return [name for name in QP_BACKENDS if name in qpsolvers.available_solvers]


def get_backend(name: str) -> ModuleType:
    if name not in QP_BACKENDS:
        raise UnknownMethodError(f"unknown QP backend {name!r}; available: {list(QP_BACKENDS)}")
    import qpsolvers

    if name not in qpsolvers.available_solvers:
        raise UnknownMethodError(f"QP backend {name!r} is not installed here "
                                 f"(installed: {qpsolvers.available_solvers})")
    return QP_BACKENDS[name]


@dataclass
class QPResult:
    """One QP solve: the step, the backend's claim, residuals recomputed by qpsolvers.

    ``y`` holds the equality multipliers in the sign convention ``g = A^T y`` at a
    stationary point (qpsolvers' ``Px + q + A^T y + ... = 0`` negated); ``z`` those of the
    inequalities ``G x <= h`` if any, in qpsolvers' sign (``>= 0``)."""

    x: np.ndarray | None
    found: bool
    seconds: float
    backend: str
    primal_residual: float = np.nan
    dual_residual: float = np.nan
    duality_gap: float = np.nan
    error: str = ""
    y: np.ndarray | None = None
    warnings: tuple = ()
    z: np.ndarray | None = None


def solve_qp(H, q, A, b, lb, ub, backend: str, *, eps_abs: float = 1e-9,
             eps_rel: float | None = None, time_limit: float | None = None, initvals=None,
             options: dict | None = None, G=None, h=None) -> QPResult:
    """``min ½ x^T H x + q^T x  s.t.  A x = b,  G x <= h,  lb <= x <= ub`` with ``backend``
    (``G``, ``h`` optional).

    ``H`` and ``A`` are converted to CSC for sparse backends and to dense arrays for dense
    ones; exceptions of the backend are caught and reported (``found=False``, ``error``).
    """
    import qpsolvers

    mod = get_backend(backend)
    eps_rel = eps_abs if eps_rel is None else eps_rel
    if mod.SPARSE:
        H, A = sp.csc_matrix(H), sp.csc_matrix(A)
        G = None if G is None else sp.csc_matrix(G)
    else:
        H = H.toarray() if sp.issparse(H) else np.asarray(H)
        A = A.toarray() if sp.issparse(A) else np.asarray(A)
        G = G.toarray() if sp.issparse(G) else G
    opts = {**mod.DEFAULTS, **mod.tolerance_options(eps_abs, eps_rel)}
    if time_limit is not None:
        opts.update(mod.time_limit_options(time_limit))
    opts.update(options or {})
    prob = qpsolvers.Problem(H, q, G, h, A, b, lb, ub)
    t = time.perf_counter()
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        try:
            sol = qpsolvers.solve_problem(prob, solver=backend,
                                          initvals=initvals if mod.WARM_START else None, **opts)
        except Exception as exc:  # a backend failure is a result, not a crash of the sweep
            return QPResult(None, False, time.perf_counter() - t, backend,
                            error=f"{type(exc).__name__}: {exc}")
    seconds = time.perf_counter() - t
    notes = tuple(str(w.message) for w in caught)
    if not sol.found or sol.x is None or not np.all(np.isfinite(sol.x)):
        return QPResult(None, False, seconds, backend, error="no solution found; " +
                        "; ".join(notes), warnings=notes)
    y = None if sol.y is None else -np.asarray(sol.y, float)
    z = None if G is None or sol.z is None else np.asarray(sol.z, float)
    return QPResult(np.asarray(sol.x, float), True, seconds, backend,
                    float(sol.primal_residual()), float(sol.dual_residual()),
                    float(sol.duality_gap()), y=y, warnings=notes, z=z)
