"""The paper's closed-form results as oracles (§III corollary, §IV lemmas, Fig. 1)."""

from __future__ import annotations

import numpy as np
import pytest

import meetingtime as mt
from meetingtime import graphs


def tour(n: int, step: int = 1) -> np.ndarray:
    """Hamiltonian tour i -> i + step (mod n) as a permutation matrix."""
    P = np.zeros((n, n))
    P[np.arange(n), (np.arange(n) + step) % n] = 1.0
    return P


@pytest.mark.parametrize("n", [3, 5, 7, 9, 11])
@pytest.mark.parametrize("method", ["dense", "sparse", "krylov", "auto"])
def test_ring_lemma_odd_n(n, method):
    """Lemma (equally good strategies): evader on a Hamiltonian tour, odd n: staying put
    (uniform) and the reverse tour both give (n + 1) / 2."""
    u = np.full(n, 1.0 / n)
    stay = mt.mean_meeting_time(np.eye(n), tour(n), u, u, method=method)
    reverse = mt.mean_meeting_time(tour(n, -1), tour(n), u, u, method=method)
    assert stay == pytest.approx((n + 1) / 2, rel=1e-12)
    assert reverse == pytest.approx((n + 1) / 2, rel=1e-12)


@pytest.mark.parametrize("n", [4, 6, 8])
def test_even_ring_opposite_tours_never_meet(n):
    """Even n: opposite tours keep the parity of the gap, so pairs at odd distance never
    meet (the paper's reason why the reverse tour is bad for n = 6)."""
    M = mt.meeting_times(tour(n, -1), tour(n))
    i, j = np.indices((n, n))
    assert np.all(np.isinf(M[(i - j) % 2 == 1]))
    assert np.all(np.isfinite(M[(i - j) % 2 == 0]))
    u = np.full(n, 1.0 / n)
    assert mt.mean_meeting_time(tour(n, -1), tour(n), u, u) == np.inf
    # pursuer i -> i - 1, evader j -> j + 1: the gap g = i - j (mod n) shrinks by 2 a step
    g = (i - j) % n
    even = (g % 2 == 0) & (g > 0)
    assert np.allclose(M[even], g[even] / 2)
    assert np.allclose(np.diag(M), n / 2)


@pytest.mark.parametrize("n", [3, 5, 6])
def test_complete_graph_lemma(n):
    """Lemma 2: against P_e = (1/n) 1 1^T any pursuer gives mean meeting time n."""
    rng = np.random.default_rng(n)
    P_e = np.full((n, n), 1.0 / n)
    for _ in range(5):
        W = rng.random((n, n)) ** 3
        P_p = W / W.sum(1, keepdims=True)
        assert mt.mean_meeting_time(P_p, P_e) == pytest.approx(n, rel=1e-10)
    assert mt.mean_meeting_time(np.eye(n), P_e, np.full(n, 1 / n)) == pytest.approx(n)


def test_fig1_two_node_example():
    """Fig. 1: (i) a pair with finite meeting times; (ii) both agents swapping nodes from
    (1,2) or (2,1) never meet: no walk to the diagonal of the Kronecker graph."""
    swap = np.array([[0.0, 1.0], [1.0, 0.0]])
    lazy = np.full((2, 2), 0.5)
    M1 = mt.meeting_times(lazy, swap)
    assert np.all(np.isfinite(M1))
    assert np.allclose(M1, 2.0)  # each step meets w.p. 1/2
    M2 = mt.meeting_times(swap, swap)
    assert np.isinf(M2[0, 1]) and np.isinf(M2[1, 0])
    assert np.all(np.isfinite(np.diag(M2)))
    assert np.allclose(np.diag(M2), 1.0)


@pytest.mark.parametrize("graph", [graphs.ring(6), graphs.grid(3, 3), graphs.complete(4)])
def test_corollary_stationary_evader_is_hitting_times(graph):
    """Corollary: meeting times against the identity evader are the hitting times
    (checked against the fundamental-matrix formula, an independent computation)."""
    rng = np.random.default_rng(1)
    W = graph * (0.1 + rng.random(graph.shape))
    P = W / W.sum(1, keepdims=True)
    H = mt.hitting_times(P, method="fundamental")
    M = mt.meeting_times(P, np.eye(P.shape[0]))
    assert np.allclose(M, H, rtol=1e-10)
    pi = mt.stationary_distribution(P)
    assert np.allclose(np.diag(H), 1 / pi)
    # remark: with pi_e = pi_p the mean meeting time is the (paper's) Kemeny constant
    K = mt.kemeny_constant(P)
    assert mt.mean_meeting_time(P, np.eye(P.shape[0]), pi, pi) == pytest.approx(K)
    ev = np.sort_complex(np.linalg.eigvals(P))[:-1]
    assert K == pytest.approx(1 + np.sum(1 / (1 - ev)).real, rel=1e-10)
    assert mt.kemeny_constant(P, convention="classical") == pytest.approx(K - 1)


@pytest.mark.parametrize("n", [3, 4, 7])
def test_kemeny_tour_is_n_plus_one_over_two(n):
    assert mt.kemeny_constant(tour(n)) == pytest.approx((n + 1) / 2)


def test_complete_graph_reversible_kemeny_closed_form():
    """P = (J - I)/(n - 1): eigenvalues 1 and -1/(n-1), so K = 1 + (n-1)^2/n (NOTES.md)."""
    for n in (3, 5, 8):
        P = (np.ones((n, n)) - np.eye(n)) / (n - 1)
        assert mt.kemeny_constant(P) == pytest.approx(1 + (n - 1) ** 2 / n)


def test_ring5_reference_values():
    """Values from an independent implementation (NOTES.md): ring 5, RW pursuer vs RW
    evader 5.9091 and the Hamiltonian tour vs RW 5.0909."""
    P = mt.random_walk(graphs.ring(5))
    assert mt.mean_meeting_time(P, P) == pytest.approx(5.9091, abs=1e-4)
    u = np.full(5, 0.2)
    assert mt.mean_meeting_time(tour(5), P, u) == pytest.approx(5.0909, abs=1e-4)
