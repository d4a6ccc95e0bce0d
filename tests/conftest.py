"""Shared fixtures and hypothesis strategies: random chains of the kinds the issue lists
(non-reversible, reversible, periodic, reducible, with and without never-meeting pairs)."""

from __future__ import annotations

import numpy as np
from hypothesis import HealthCheck, settings
from hypothesis import strategies as st

settings.register_profile(
    "ci", max_examples=40, deadline=None, suppress_health_check=[HealthCheck.too_slow]
)
settings.load_profile("ci")


def normalise(W: np.ndarray) -> np.ndarray:
    return W / W.sum(axis=1, keepdims=True)


def random_chain(rng: np.random.Generator, n: int, kind: str) -> np.ndarray:
    """A transition matrix of the given kind; positive entries are at least ~0.05 of their
    row so that meeting times stay moderate (relative comparisons stay meaningful)."""
    if kind == "dense":
        return normalise(0.05 + rng.random((n, n)))
    if kind == "sparse":
        W = (0.05 + rng.random((n, n))) * (rng.random((n, n)) < 0.4)
        W[np.arange(n), rng.permutation(n)] += 0.5  # at least one entry per row
        return normalise(W)
    if kind == "reversible":
        W = (0.05 + rng.random((n, n))) * (rng.random((n, n)) < 0.6)
        W = W + W.T + np.diag(0.1 + rng.random(n))
        return normalise(W)
    if kind == "periodic":
        perm = np.roll(np.arange(n), 1)
        P = np.zeros((n, n))
        P[np.arange(n), perm] = 1.0
        return P
    if kind == "lazy_tour":
        P = np.zeros((n, n))
        P[np.arange(n), np.roll(np.arange(n), 1)] = 1.0
        eps = 0.01 + 0.2 * rng.random()
        return (1 - eps) * P + eps * np.eye(n)
    if kind == "reducible":
        # two closed classes {0..k-1}, {k..n-1} plus a transient first state feeding both
        k = max(1, n // 2)
        P = np.zeros((n, n))
        P[:k, :k] = normalise(0.05 + rng.random((k, k)))
        if n - k:
            P[k:, k:] = normalise(0.05 + rng.random((n - k, n - k)))
        P[0] = normalise(0.05 + rng.random((1, n)))[0]
        return P
    raise ValueError(kind)


KINDS = ["dense", "sparse", "reversible", "periodic", "lazy_tour", "reducible"]


@st.composite
def chain_pairs(draw, n_min: int = 2, n_max: int = 7, kinds=tuple(KINDS)):
    n = draw(st.integers(n_min, n_max))
    seed = draw(st.integers(0, 2**32 - 1))
    kp, ke = draw(st.sampled_from(kinds)), draw(st.sampled_from(kinds))
    rng = np.random.default_rng(seed)
    return random_chain(rng, n, kp), random_chain(rng, n, ke)
