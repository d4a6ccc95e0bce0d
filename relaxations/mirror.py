r"""Entropic mirror descent over edge flows with fixed marginals.

Minimise ``f(F)`` over flows ``F >= 0`` on a fixed support with row and column sums ``π``
(a chain ``P = Π^{-1} F`` with stationary ``π``), optionally symmetric (``π``-reversible).
Each step is the Bregman (KL) projection of ``F ⊙ exp(-η ∇f(F))`` onto that set, which is
a Sinkhorn–Knopp scaling (symmetric scaling in the reversible case) — the max-entropy
machinery of :mod:`relaxations.entropy`.  The step ``η`` backtracks until an Armijo
decrease holds (infinite values are rejected) and grows by 1.5 after each success.
"""

from __future__ import annotations

import time

import numpy as np
import scipy.sparse as sp

from ._common import _sinkhorn

__all__ = ["entropic_mirror_descent"]


def entropic_mirror_descent(value_and_grad, value, F0: np.ndarray, pi: np.ndarray, *,
                            symmetric: bool, tol: float = 1e-10, max_iter: int = 5000,
                            time_limit: float | None = None):
    """Returns ``(F, f, iterations, status, history)``.

    ``value_and_grad(F) -> (f, ∂f/∂F)`` and ``value(F) -> f`` (``inf`` allowed).  Stops
    when an accepted step improves ``f`` by less than ``tol · |f|``.
    """
    t0 = time.perf_counter()
    S = F0 > 0
    F = F0.copy()
    val, G = value_and_grad(F)
    eta = 1.0 / max(np.abs(G[S]).max(), 1e-12)
    status, it, history = "max_iter", 0, []
    for it in range(1, max_iter + 1):
        if time_limit is not None and time.perf_counter() - t0 > time_limit:
            status = "time_limit"
            break
        if symmetric:
            G = (G + G.T) / 2
        accepted = False
        for _ in range(40):
            E = np.zeros_like(F)
            gs = G[S]
            E[S] = F[S] * np.exp(-eta * (gs - gs[np.isfinite(gs)].min()))
            if not ((E.sum(1) > 0).all() and (E.sum(0) > 0).all()):
                eta /= 2  # exp(-η Δg) underflowed a whole row or column: a shorter step
                continue
            with np.errstate(divide="ignore", over="ignore", invalid="ignore"):
                Fn = _sinkhorn(sp.csr_array(E), pi, 1e-14, 10_000)[0].toarray()
            if not np.all(np.isfinite(Fn)) or (Fn.sum(1) <= 0).any():
                eta /= 2  # the scaling under- or overflowed: a shorter step
                continue
            if symmetric:
                Fn = (Fn + Fn.T) / 2
            vn = value(Fn)
            if np.isfinite(vn) and vn <= val + 1e-4 * np.sum(G * (Fn - F)):
                accepted = True
                break
            eta /= 2
        if not accepted:
            status = "line_search_failed"
            break
        improvement = val - vn
        F = Fn
        val, G = value_and_grad(F)
        history.append({"iter": it, "f": val, "eta": eta})
        eta *= 1.5
        if improvement <= tol * abs(val):
            status = "converged"
            break
    return F, val, it, status, history
