"""State reduction: entrywise-accurate stationary distributions and hitting times.

Both quantities solve a singular M-matrix system built from ``I - P``.  Gaussian
elimination on it subtracts nearly equal numbers when the chain is nearly decomposable
(blocks coupled by entries of ``1e-8``), and the fundamental-matrix formula
``H_ij = (Z_jj - Z_ij) / π_j`` subtracts entries of size ``1 / coupling``.  State
reduction never subtracts: eliminating state ``k`` from a chain censors it,

    W[i, l] += W[i, k] W[k, l] / d_k,        d_k = Σ_{l ≠ k, l remaining} W[k, l],

where the pivot ``d_k = 1 - W[k, k]`` is computed as the sum of the row's off-diagonal
entries (the chain restricted to the remaining states is again stochastic).  Every
operation adds nonnegative numbers or divides them, so each entry is computed to a
relative error of a modest multiple of the unit roundoff, whatever the condition number
(Grassmann, Taksar, Heyman, *Oper. Res.* 33 (1985); O'Cinneide, *Numer. Math.* 65 (1993);
Stewart, *Introduction to the Numerical Solution of Markov Chains*, §2.7).

* :func:`gth_stationary` is the GTH algorithm: eliminate states ``n-1, ..., 1``, then
  back-substitute ``π_k = Σ_{i<k} π_i W[i, k] / d_k``.  ``O(n^3 / 3)``.
* :func:`reduction_hitting_times` gives all first-passage times ``H[i, j]`` with the
  expected time per visit carried along (``b_i += W[i, k] b_k / d_k``; every state starts
  at one step).  A target must be eliminated last, so the states are split in halves:
  eliminating the half ``B`` censors the chain onto ``A`` (recurse for the targets in
  ``A``), and back-substitution through ``B``'s stored rows gives the times from ``B`` to
  those targets.  ``T(n) = 2 T(n/2) + O(n^3)``, so ``O(n^3)`` in all, against ``O(n^4)``
  for one elimination per target.  Return times follow as
  ``H[j, j] = 1 + Σ_{l ≠ j} P[j, l] H[l, j]``, a sum of positive terms.

Both need an irreducible chain (every pivot is then positive).
"""

from __future__ import annotations

import numpy as np

__all__ = ["gth_ldu", "gth_stationary", "reduction_hitting_times"]


def gth_stationary(P: np.ndarray) -> np.ndarray:
    """Stationary distribution of an irreducible dense chain by the GTH algorithm.

    Parameters
    ----------
    P : ndarray
        ``(n, n)`` irreducible transition matrix (its diagonal is never read: the pivots
        are off-diagonal row sums).

    Returns
    -------
    ndarray
        ``π`` with ``π^T P = π^T``, ``Σ π = 1``, each entry to a small relative error.
    """
    A = np.array(P, dtype=np.float64)
    n = A.shape[0]
    for k in range(n - 1, 0, -1):
        d = A[k, :k].sum()
        A[:k, k] /= d
        A[:k, :k] += np.outer(A[:k, k], A[k, :k])
    pi = np.zeros(n)
    pi[0] = 1.0
    for k in range(1, n):
        pi[k] = pi[:k] @ A[:k, k]
    return pi / pi.sum()


def gth_ldu(W: np.ndarray, exit: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Eliminate every state of a substochastic block in order: ``W`` its off-diagonal
    transition weights, ``exit`` each row's mass leaving the block (to absorbing states).

    Returns ``(W', d)``: the pivots ``d_t = exit_t + Σ_{s>t} W'[t, s]`` (never ``1 - W_tt``
    by subtraction) and ``W'`` holding the factors in place, so that
    ``I - W = L D U`` with ``L = I - tril(W', -1) / d`` (columns) and
    ``U = I - triu(W', 1) / d`` (rows).  ``W`` and ``exit`` are not changed.
    """
    W = np.array(W, dtype=np.float64)
    np.fill_diagonal(W, 0.0)
    r = np.array(exit, dtype=np.float64)
    m = r.size
    d = np.empty(m)
    for t in range(m):
        row = W[t, t + 1:]
        d[t] = r[t] + row.sum()
        f = W[t + 1:, t] / d[t]
        W[t + 1:, t + 1:] += np.outer(f, row)
        r[t + 1:] += f * r[t]
    return W, d


def _censor(W: np.ndarray, b: np.ndarray, elim: np.ndarray, keep: np.ndarray):
    """Eliminate the states ``elim`` (in order) from the chain on ``elim ∪ keep``.

    Returns the censored chain on ``keep`` (off-diagonal weights, times per visit) and the
    rows of the eliminated states at their elimination, normalised by their pivots, for
    back-substitution: ``h_t = c_t + U[t, t+1:] @ h[t+1:]``.
    """
    idx = np.concatenate([elim, keep])
    A = W[np.ix_(idx, idx)]
    c = b[idx].copy()
    e = elim.size
    for t in range(e):
        row = A[t, t + 1:]
        d = row.sum()
        f = A[t + 1:, t] / d
        A[t + 1:, t + 1:] += np.outer(f, row)
        c[t + 1:] += f * c[t]
        row /= d
        c[t] /= d
    Wk = A[e:, e:].copy()
    np.fill_diagonal(Wk, 0.0)
    return Wk, c[e:].copy(), A[:e], c[:e]


def _back_substitute(U: np.ndarray, c: np.ndarray, h_keep: np.ndarray) -> np.ndarray:
    """Hitting times from the eliminated states, given them on the kept states
    (one column per target)."""
    e = U.shape[0]
    h = np.vstack([np.zeros((e, h_keep.shape[1])), h_keep])
    for t in range(e - 1, -1, -1):
        h[t] = c[t] + U[t, t + 1:] @ h[t + 1:]
    return h[:e]


def _first_passage(W: np.ndarray, b: np.ndarray) -> np.ndarray:
    """``H[i, j]`` for ``i ≠ j`` (zero diagonal) of the chain ``W`` with times ``b``."""
    m = b.size
    if m == 1:
        return np.zeros((1, 1))
    half = m // 2
    A, B = np.arange(half), np.arange(half, m)
    H = np.zeros((m, m))
    for keep, elim in ((A, B), (B, A)):
        Wk, bk, U, c = _censor(W, b, elim, keep)
        H_kk = _first_passage(Wk, bk)
        H[np.ix_(keep, keep)] = H_kk
        H[np.ix_(elim, keep)] = _back_substitute(U, c, H_kk)
    return H


def reduction_hitting_times(P: np.ndarray) -> np.ndarray:
    """All first-passage times of an irreducible dense chain by state reduction.

    ``H[i, j] = E[min{t >= 1 : X_t = j} | X_0 = i]``; the diagonal holds the return
    times ``1 / π_j``.  ``O(n^3)`` time, ``O(n^2)`` memory per recursion level.
    """
    P = np.asarray(P, dtype=np.float64)
    W = P.copy()
    np.fill_diagonal(W, 0.0)
    H = _first_passage(W, np.ones(P.shape[0]))
    np.fill_diagonal(H, 1.0 + np.einsum("jl,lj->j", W, H))
    return H
