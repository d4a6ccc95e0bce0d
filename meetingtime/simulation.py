"""The distribution of the capture time, exactly and by Monte Carlo (beyond the paper).

The pair of walkers is a Markov chain on node pairs; the distribution of the pair at
time ``t``, given no meeting before, evolves as ``X_{t+1} = P_p^T offdiag(X_t) P_e`` —
the transpose (adjoint) of the meeting-time operator.  The mass landing on the diagonal
at step ``t`` is ``P(T = t)``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp

from .chains import stationary_distribution, validate_chain
from .errors import (
    DimensionMismatchError,
    InvalidDistributionError,
    InvalidOptionError,
    MeetingTimeError,
)
from .linsolve.base import _sandwich_t

__all__ = ["SimulationResult", "capture_probability", "simulate_meeting"]


def _start_matrix(P_p, P_e, start) -> np.ndarray:
    n = P_p.shape[0]
    if start is None:
        return np.outer(stationary_distribution(P_p), stationary_distribution(P_e))
    if isinstance(start, tuple) and len(start) == 2:
        i, j = start
        if not (0 <= i < n and 0 <= j < n):
            raise MeetingTimeError(f"start pair {start} outside 0..{n - 1}")
        X = np.zeros((n, n))
        X[i, j] = 1.0
        return X
    X = np.asarray(start, dtype=float)
    if X.shape != (n, n):
        raise DimensionMismatchError(f"start distribution has shape {X.shape}, expected {(n, n)}")
    if (X < 0).any() or abs(X.sum() - 1) > 1e-9:
        raise InvalidDistributionError("start must be a probability distribution over pairs")
    return X


def capture_probability(P_p, P_e, horizon: int, start=None) -> np.ndarray:
    """``P(T <= t)`` for ``t = 1, ..., horizon``.

    Parameters
    ----------
    P_p, P_e : array_like or sparse
        Pursuer and evader chains.
    horizon : int
        Last time step.
    start : None, (i, j) or (n, n) array
        ``None``: pursuer and evader drawn independently from their (unique) stationary
        distributions, ``π_p π_e^T``; a pair ``(i, j)``; or any distribution over pairs
        (e.g. ``np.outer(pi_p, pi_e)`` for chains with several stationary distributions).

    Returns
    -------
    ndarray of shape (horizon,)
        Nondecreasing; ``1 - P(T <= t)`` is the survival function of the capture time.
        Cost ``O(horizon n nnz)``.
    """
    P_p = validate_chain(P_p, name="P_p")
    P_e = validate_chain(P_e, name="P_e")
    if P_p.shape != P_e.shape:
        raise DimensionMismatchError("pursuer and evader have different node counts")
    if isinstance(horizon, bool) or not isinstance(horizon, int | np.integer) or horizon < 1:
        raise InvalidOptionError(f"horizon must be an integer >= 1, not {horizon!r}")
    X = _start_matrix(P_p, P_e, start)
    out = np.empty(int(horizon))
    caught = 0.0
    for t in range(int(horizon)):
        if t:
            np.fill_diagonal(X, 0.0)  # pairs that met have stopped
        X = _sandwich_t(P_p, X, P_e)
        caught += float(np.trace(X))
        out[t] = caught
    return np.minimum(out, 1.0)


def _dense_chain(P, name: str) -> np.ndarray:
    P = validate_chain(P, name=name)
    return P.toarray() if sp.issparse(P) else P


@dataclass(frozen=True)
class SimulationResult:
    """Monte Carlo meeting times.

    Attributes
    ----------
    times : ndarray of float
        One meeting time per run; ``inf`` for runs still apart after ``max_steps``.
    """

    times: np.ndarray
    max_steps: int

    @property
    def censored(self) -> int:
        return int(np.sum(~np.isfinite(self.times)))

    @property
    def mean(self) -> float:
        return float(np.mean(self.times))

    @property
    def stderr(self) -> float:
        """Standard error of the mean (``inf`` if any run was censored)."""
        if self.censored:
            return np.inf
        return float(np.std(self.times, ddof=1) / np.sqrt(self.times.size))

    def confidence_interval(self, z: float = 3.29) -> tuple[float, float]:
        """``mean ± z · stderr`` (default z: 99.9 % normal interval)."""
        return self.mean - z * self.stderr, self.mean + z * self.stderr


def simulate_meeting(
    P_p, P_e, i: int, j: int, runs: int, seed: int, *, max_steps: int = 100_000
) -> SimulationResult:
    """Simulate ``runs`` independent pursuer/evader pairs from ``(i, j)`` until they meet.

    Vectorised over runs: each step draws every active walker's next node by inverse-CDF
    sampling from its row.  An independent oracle for :func:`meeting_times`.
    """
    P, Q = _dense_chain(P_p, "P_p"), _dense_chain(P_e, "P_e")
    if P.shape != Q.shape:
        raise DimensionMismatchError("pursuer and evader have different node counts")
    n = P.shape[0]
    if not (0 <= i < n and 0 <= j < n):
        raise MeetingTimeError(f"start pair ({i}, {j}) outside 0..{n - 1}")
    if runs < 1:
        raise MeetingTimeError("runs must be >= 1")
    rng = np.random.default_rng(seed)
    cP, cQ = np.cumsum(P, axis=1), np.cumsum(Q, axis=1)
    cP[:, -1] = cQ[:, -1] = np.inf  # guard against round-off in the last bin
    x = np.full(runs, i)
    y = np.full(runs, j)
    times = np.full(runs, np.inf)
    active = np.arange(runs)
    for t in range(1, max_steps + 1):
        u, v = rng.random(active.size), rng.random(active.size)
        x[active] = (cP[x[active]] < u[:, None]).sum(axis=1)
        y[active] = (cQ[y[active]] < v[:, None]).sum(axis=1)
        met = x[active] == y[active]
        times[active[met]] = t
        active = active[~met]
        if not active.size:
            break
    return SimulationResult(times, max_steps)
