"""Registry of linear-solve methods for the meeting-time system.

Each method is one module exposing ``SPEC`` (:class:`~meetingtime.linsolve.base.MethodSpec`);
adding a method is adding a module and listing it in ``_MODULES``.  ``"auto"`` picks one
by size, sparsity and finiteness (:func:`choose_method`).
"""

from __future__ import annotations

import numpy as np
import scipy.sparse as sp

from ..errors import InvalidOptionError, MemoryBudgetError, UnknownMethodError
from . import dense, krylov, sparse
from .base import MeetingSystem, MethodSpec, SolveStats, default_memory_limit

__all__ = [
    "DENSE_MAX_N",
    "MeetingSystem",
    "MethodSpec",
    "SolveStats",
    "available_methods",
    "choose_method",
    "factorize",
    "get_method",
]

_MODULES = (dense, sparse, krylov)
_REGISTRY: dict[str, MethodSpec] = {m.SPEC.name: m.SPEC for m in _MODULES}

DENSE_MAX_N = 20
SPARSE_MAX_N = 60


def available_methods() -> list[str]:
    """Names accepted by ``method=`` (``"auto"`` included)."""
    return ["auto", *_REGISTRY]


def get_method(name: str) -> MethodSpec:
    try:
        return _REGISTRY[name]
    except KeyError:
        raise UnknownMethodError(
            f"unknown meeting-time method {name!r}; available: {available_methods()}"
        ) from None


def _nnz(P) -> int:
    return int(P.nnz) if sp.issparse(P) else int(np.count_nonzero(P))


def choose_method(n: int, all_finite: bool, stochastic: bool = True) -> str:
    """``"dense"`` for ``n <= 20``; ``"sparse"`` when some pairs never meet or the rows do
    not sum to 1 (an optimizer's infeasible iterate), for ``n <= 60`` — the fast
    capacitance path of ``"krylov"`` needs all pairs finite and stochastic chains;
    ``"krylov"`` otherwise.  Thresholds from ``meetingtime bench linsolve`` (one solve)
    and, for ``"dense"`` inside an optimizer (per-point set-up included),
    ``meetingtime design --graph grid:4x4 --method sqp --eval-method dense|krylov``."""
    if n <= DENSE_MAX_N:
        return "dense"
    if not (all_finite and stochastic) and n <= SPARSE_MAX_N:
        return "sparse"
    return "krylov"


def factorize(
    P_p, P_e, finite: np.ndarray, method: str = "auto", *, memory_limit: int | None = None,
    **options,
) -> MeetingSystem:
    """Build the meeting-time system of ``(P_p, P_e)`` with ``method``.

    Options a method does not take are dropped (the iterative method's ``rtol`` passed to
    ``"auto"`` that picks a direct one); an option no method takes is an error.

    Raises
    ------
    UnknownMethodError
        For an unregistered name.
    InvalidOptionError
        For an option no registered method takes.
    MemoryBudgetError
        Before allocating anything, if the method's memory estimate exceeds
        ``memory_limit`` (default half the physical memory); names a method that fits.
    """
    n = P_p.shape[0]
    if method == "auto":
        rows = max(float(np.abs(np.asarray(P.sum(axis=1)).ravel() - 1).max()) for P in (P_p, P_e))
        method = choose_method(n, bool(np.all(finite)), rows <= 1e-8)
    spec = get_method(method)
    known = set().union(*(m.options for m in _REGISTRY.values()))
    unknown = sorted(set(options) - known)
    if unknown:  # a misspelt option is an error, never silently ignored
        raise InvalidOptionError(f"unknown meeting-time option(s) {', '.join(unknown)}; the "
                                 f"methods take {', '.join(sorted(known))}")
    # the options of one method (the iterative one's rtol, ...) are not another's business
    options = {k: v for k, v in options.items() if k in spec.options}
    limit = default_memory_limit() if memory_limit is None else memory_limit
    nnz_p, nnz_e = _nnz(P_p), _nnz(P_e)
    need = spec.memory_bytes(n, nnz_p, nnz_e)
    if need > limit:
        fits = [
            m for m in ("krylov", "sparse", "dense")
            if m in _REGISTRY and _REGISTRY[m].memory_bytes(n, nnz_p, nnz_e) <= limit
        ]
        raise MemoryBudgetError(
            f"method {method!r} needs about {need / 2**30:.1f} GiB for n = {n} "
            f"(limit {limit / 2**30:.1f} GiB); use method={fits[0]!r}"
            if fits
            else f"no method fits n = {n} in {limit / 2**30:.3g} GiB"
        )
    return spec.factorize(P_p, P_e, finite, **options)
