"""Chains that stress the core's accuracy, and a high-precision referee.

The families are those of the numerical Markov-chain literature (Stewart, *Introduction
to the Numerical Solution of Markov Chains*, ch. 2 and 6): dense random chains, sparse
random walks, reversible chains, nearly periodic ones (a tour with a small lazy
perturbation) and *nearly completely decomposable* ones (blocks coupled by entries of
size ``eps``), whose ``I - P`` has condition number of order ``1 / eps``.

The referee solves the same equations in :mod:`mpmath` at 50 significant digits: the
stationary distribution from ``(I - P^T) π = 0, Σ π = 1`` and each target's first-passage
times from ``(I - P_{-j,-j}) h = 1``, the return time ``1 + Σ_l p_jl h_l``.  Its answers
are exact to far below double precision for every chain here, so the error of a float64
method is measured against them entrywise.
"""

from __future__ import annotations

import numpy as np

__all__ = ["CHAIN_FAMILIES", "make_chain", "referee_hitting_times", "referee_stationary"]


def _normalise(W: np.ndarray) -> np.ndarray:
    return W / W.sum(axis=1, keepdims=True)


def _dense(n: int, rng) -> np.ndarray:
    return _normalise(rng.random((n, n)))


def _sparse(n: int, rng) -> np.ndarray:
    W = (rng.random((n, n)) < 3.0 / n) * rng.random((n, n))
    W += np.roll(np.eye(n), 1, axis=1) * rng.random(n)[:, None]  # a cycle: irreducible
    return _normalise(W + np.eye(n) * 1e-3)


def _reversible(n: int, rng) -> np.ndarray:
    S = rng.random((n, n))
    return _normalise(S + S.T)


def _nearly_periodic(n: int, rng, eps: float = 1e-6) -> np.ndarray:
    return _normalise(np.roll(np.eye(n), 1, axis=1) + eps * rng.random((n, n)))


def _nearly_decomposable(n: int, rng, eps: float = 1e-8, blocks: int = 2) -> np.ndarray:
    sizes = np.full(blocks, n // blocks)
    sizes[: n % blocks] += 1
    W = eps * rng.random((n, n))
    start = 0
    for s in sizes:
        W[start:start + s, start:start + s] = rng.random((s, s))
        start += s
    return _normalise(W)


CHAIN_FAMILIES = {
    "dense": _dense,
    "sparse": _sparse,
    "reversible": _reversible,
    "periodic": _nearly_periodic,
    "decomposable": _nearly_decomposable,
}


def make_chain(spec: str) -> np.ndarray:
    """A chain from ``family:n:seed[:eps]`` (``decomposable:20:0:1e-8``)."""
    family, n, seed, *rest = spec.split(":")
    make = CHAIN_FAMILIES[family]
    rng = np.random.default_rng(int(seed))
    return make(int(n), rng, float(rest[0])) if rest else make(int(n), rng)


def _mp_matrix(P: np.ndarray, dps: int):
    import mpmath

    mpmath.mp.dps = dps
    return mpmath, mpmath.matrix([[mpmath.mpf(float(x)) for x in row] for row in P])


def _mp_rows(P: np.ndarray, dps: int):
    """``P`` in mpmath with each row rescaled to sum to one exactly (at ``dps`` digits):
    the referee answers for the stochastic chain the float64 data stand for."""
    mpmath, A = _mp_matrix(P, dps)
    n = P.shape[0]
    for i in range(n):
        s = mpmath.fsum(A[i, j] for j in range(n))
        for j in range(n):
            A[i, j] /= s
    return mpmath, A


def referee_stationary(P: np.ndarray, dps: int = 50) -> np.ndarray:
    """``π`` of an irreducible chain at ``dps`` digits, rounded to float64."""
    mpmath, A = _mp_rows(P, dps)
    n = P.shape[0]
    M = mpmath.matrix(n, n)
    for i in range(n):
        for j in range(n):
            M[i, j] = (1 if i == j else 0) - A[j, i]
    for j in range(n):
        M[n - 1, j] = 1
    rhs = mpmath.matrix([0] * (n - 1) + [1])
    x = mpmath.lu_solve(M, rhs)
    return np.array([float(x[i]) for i in range(n)])


def referee_hitting_times(P: np.ndarray, dps: int = 50) -> np.ndarray:
    """``H[i, j] = E[min{t >= 1 : X_t = j} | X_0 = i]`` at ``dps`` digits (per target)."""
    mpmath, A = _mp_rows(P, dps)
    n = P.shape[0]
    H = np.zeros((n, n))
    for j in range(n):
        rest = [i for i in range(n) if i != j]
        M = mpmath.matrix(n - 1, n - 1)
        for a, i in enumerate(rest):
            for c, k in enumerate(rest):
                M[a, c] = (1 if i == k else 0) - A[i, k]
        h = mpmath.lu_solve(M, mpmath.matrix([1] * (n - 1)))
        for a, i in enumerate(rest):
            H[i, j] = float(h[a])
        H[j, j] = float(1 + mpmath.fsum(A[j, k] * h[c] for c, k in enumerate(rest)))
    return H


def referee_meeting_times(P_p: np.ndarray, P_e: np.ndarray, dps: int = 50) -> np.ndarray:
    """Meeting times of a pair of irreducible chains whose every pair meets (Theorem 1):
    the off-diagonal pairs solve ``(I - K_OO) x = 1`` at ``dps`` digits, the diagonal is
    ``1 + K_DO x``."""
    mpmath, A = _mp_rows(P_p, dps)
    _, B = _mp_rows(P_e, dps)
    n = P_p.shape[0]
    off = [(i, j) for j in range(n) for i in range(n) if i != j]
    pos = {p: a for a, p in enumerate(off)}
    M = mpmath.matrix(len(off), len(off))
    for a, (i, j) in enumerate(off):
        M[a, a] = 1
        for (k, l), c in pos.items():
            M[a, c] -= A[i, k] * B[j, l]
    x = mpmath.lu_solve(M, mpmath.matrix([1] * len(off)))
    out = np.zeros((n, n))
    for (i, j), a in pos.items():
        out[i, j] = float(x[a])
    for k in range(n):
        out[k, k] = float(1 + mpmath.fsum(A[k, i] * B[k, j] * x[c]
                                          for (i, j), c in pos.items()))
    return out


# --- the methods compared by the accuracy suites ------------------------------------

def _lapack(P):
    """The textbook float64 route: ``π`` from ``(I - P^T) π = 0`` with one equation
    replaced by ``Σ π = 1`` (LAPACK LU), ``H`` by the fundamental matrix."""
    n = P.shape[0]
    A = np.eye(n) - P.T
    A[-1] = 1.0
    pi = np.linalg.solve(A, np.eye(n)[-1])
    Z = np.linalg.inv(np.eye(n) - P + np.outer(np.ones(n), pi))
    return pi, (np.diag(Z)[None, :] - Z + np.eye(n)) / pi[None, :]


def _pydtmc(P):
    from pydtmc import MarkovChain

    mc = MarkovChain(P)
    H = np.column_stack([mc.mfpt_to([mc.states[j]]) for j in range(P.shape[0])])
    return np.asarray(mc.pi[0]), H


def _quantecon(P):
    import quantecon as qe

    return np.asarray(qe.MarkovChain(P).stationary_distributions[0]), None


def _deeptime(P):
    from deeptime.markov.msm import MarkovStateModel

    m = MarkovStateModel(P)
    n = P.shape[0]
    H = np.array([[m.mfpt([i], [j]) if i != j else 0.0 for j in range(n)] for i in range(n)])
    return np.asarray(m.stationary_distribution), H


def _ours(method: str):
    def run(P):
        import meetingtime as mt

        return mt.stationary_distribution(P), mt.hitting_times(P, method=method)
    return run


CHAIN_METHODS = {
    "meetingtime": _ours("auto"),
    "meetingtime/fundamental": _ours("fundamental"),
    "meetingtime/meeting": _ours("meeting"),
    "lapack": _lapack,
    "pydtmc": _pydtmc,
    "quantecon": _quantecon,
    "deeptime": _deeptime,
}


def _error(x, ref, mask=None) -> float:
    """Largest entrywise relative error (over ``mask``)."""
    x, ref = np.asarray(x, float), np.asarray(ref, float)
    if mask is not None:
        x, ref = x[mask], ref[mask]
    return float(np.max(np.abs(x - ref) / np.abs(ref)))


def measure(instance: dict, method: str, goal: float) -> dict:
    """One accuracy run: the method's answer against the referee, entrywise.

    A chain instance (``pursuer`` empty) compares ``π`` and the first-passage times
    ``H[i, j]``, ``i ≠ j`` (the peers count ``H[j, j]`` as 0); a pair instance compares the
    meeting times of ``meetingtime.meeting_times(P_p, P_e, method)``.  Each method is
    called once, untimed, on a 3-state chain first (imports, QuantEcon's JIT).
    """
    import time
    import warnings

    import meetingtime as mt

    P_e = make_chain(instance["graph"])
    n = P_e.shape[0]
    pair = bool(instance.get("pursuer"))
    if pair:
        P_p = make_chain(instance["pursuer"])
        ref = {"M": referee_meeting_times(P_p, P_e)}
        mt.meeting_times(P_p[:3, :3] / P_p[:3, :3].sum(1, keepdims=True), np.eye(3),
                         method=method)  # untimed warm-up
        t = time.perf_counter()
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always", mt.MethodFallbackWarning)
            res = mt.solve_meeting_times(P_p, P_e, method=method)
        seconds = time.perf_counter() - t
        errors = {"M": _error(res.M, ref["M"])}
        notes = res.system.stats.notes + [str(w.message) for w in caught]
        status = res.method
    else:
        ref = {"pi": referee_stationary(P_e), "H": referee_hitting_times(P_e)}
        CHAIN_METHODS[method](make_chain("dense:3:0"))  # untimed: imports, JIT, caches
        t = time.perf_counter()
        pi, H = CHAIN_METHODS[method](P_e)
        seconds = time.perf_counter() - t
        off = ~np.eye(n, dtype=bool)
        errors = {"pi": _error(pi, ref["pi"])}
        if H is not None:
            errors["H"] = _error(H, ref["H"], off)
        notes, status = [], "ok"
    worst = max(errors.values())
    return {"n": n, "found": True, "feasible": bool(worst <= goal), "max_residual": worst,
            "residuals": errors, "solve_seconds": seconds, "solver_status": status,
            "message": "; ".join(notes)[:500]}
