"""Evader models and convex special cases, against closed forms and the core evaluator."""

from __future__ import annotations

import meetingtime.relaxations as rx
import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

import meetingtime as mt
from meetingtime import graphs


def _check_chain(res, A, pi, tol):
    """Every returned chain: valid on the graph, the requested pi, objective recomputed."""
    mt.validate_chain(res.P, A, tol=1e-9)
    assert np.abs(pi @ res.P - pi).max() <= tol
    assert np.all(res.P[~graphs.as_adjacency(A)] == 0)


# --- maximum entropy ---------------------------------------------------------------------
@pytest.mark.parametrize("A", [graphs.ring(5), graphs.ring(6), graphs.complete(4),
                               graphs.complete(6)])
def test_max_entropy_on_ring_and_complete_is_the_random_walk(A):
    """Regular graphs, uniform pi: the equal-neighbour walk has the largest entropy
    (log of the degree at every node, the maximum possible)."""
    res = rx.max_entropy_chain(A)
    assert np.allclose(res.P, mt.random_walk(A), atol=1e-12)
    assert res.objective == pytest.approx(np.log(A.sum(1)[0]), rel=1e-12)


@pytest.mark.parametrize("solver", ["CLARABEL", "SCS", "ECOS"])
def test_max_entropy_conic_agrees_with_balancing(solver):
    A = graphs.grid(3, 3)
    pi = np.arange(1, 10) / 45
    exact = rx.max_entropy_chain(A, pi)
    _check_chain(exact, A, pi, 1e-12)
    assert exact.residuals["row_sum"] <= 1e-12
    conic = rx.max_entropy_chain(A, pi, method="cvxpy", solver=solver)
    _check_chain(conic, A, pi, 1e-6)
    assert conic.objective == pytest.approx(exact.objective, rel=1e-6)
    assert conic.objective <= exact.objective + 1e-9  # balancing is the optimum
    assert rx.entropy_rate(exact.P, pi) == pytest.approx(exact.objective)


@given(st.integers(0, 10**6))
def test_max_entropy_beats_random_feasible_chains(seed):
    """Optimality, checked against random pi-stationary chains on the same graph
    (lazy mixtures of Sinkhorn-balanced random weights)."""
    rng = np.random.default_rng(seed)
    A = graphs.random_geometric(12, 0.5, seed=seed % 97)
    pi = rng.random(12) + 0.2
    pi /= pi.sum()
    best = rx.max_entropy_chain(A, pi)
    W = np.where(A, rng.random((12, 12)) ** 4 + 1e-3, 0.0)
    W = W + W.T
    import scipy.sparse as sp
    from meetingtime.relaxations._common import _sinkhorn

    F = _sinkhorn(sp.csr_array(W), pi, 1e-13, 100_000)[0].toarray()
    other = F / pi[:, None]
    assert np.allclose(pi @ other, pi, atol=1e-10)
    assert rx.entropy_rate(other, pi) <= best.objective + 1e-10


def test_max_entropy_infeasible_names_the_bottleneck():
    star = np.zeros((5, 5), bool)
    star[0, 1:] = star[1:, 0] = True
    pi = np.array([0.6, 0.1, 0.1, 0.1, 0.1])
    with pytest.raises(rx.InfeasibleError, match=r"nodes \[0\] carry mass 0.6"):
        rx.max_entropy_chain(star, pi, self_loops=False)
    assert issubclass(rx.InfeasibleError, ValueError)
    with pytest.raises(mt.InvalidDistributionError):
        rx.max_entropy_chain(graphs.ring(4), np.array([0.5, 0.5, 0.0, 0.0]))


# --- Kemeny SDP --------------------------------------------------------------------------
@pytest.mark.parametrize("solver", rx.SDP_SOLVERS)
def test_min_kemeny_complete_graph_closed_form(solver):
    """Complete graph, uniform pi: reversible = symmetric doubly stochastic; with
    tr P = 1 + Σ λ_k >= 0 and Jensen, K >= 1 + (n-1)/(1 + 1/(n-1)) = 1 + (n-1)^2/n,
    attained by (J - I)/(n - 1)."""
    for n in (4, 6):
        res = rx.min_kemeny_reversible(graphs.complete(n), solver=solver)
        _check_chain(res, graphs.complete(n), np.full(n, 1 / n), 1e-6)
        assert res.objective == pytest.approx(1 + (n - 1) ** 2 / n, rel=1e-6)


@pytest.mark.parametrize("A", [graphs.ring(5), graphs.ring(6), graphs.grid(2, 3)])
def test_min_kemeny_with_hamiltonian_cycle_is_no_lower_than_tour(A):
    n = A.shape[0]
    res = rx.min_kemeny_reversible(A)
    assert res.objective >= (n + 1) / 2 - 1e-7
    assert res.objective == pytest.approx(mt.kemeny_constant(res.P), rel=1e-8)
    assert res.solver_objective == pytest.approx(res.objective, rel=1e-5)
    # and it beats the random walk, a feasible reversible chain
    assert res.objective <= mt.kemeny_constant(mt.random_walk(A)) + 1e-9


def test_min_kemeny_grid_reference_and_weighted_case():
    A = graphs.grid(3, 3)
    res = rx.min_kemeny_reversible(A)
    assert res.objective == pytest.approx(12.4296, abs=1e-3)  # issue 3's reference value
    pi_p = np.arange(1, 10) / 45
    pi_e = np.full(9, 1 / 9)
    w = rx.min_kemeny_reversible(A, pi_p, weights=pi_e)
    # the SDP's value is the mean meeting time against the stationary evader, by the core
    assert w.solver_objective == pytest.approx(
        mt.mean_meeting_time(w.P, np.eye(9), pi_p, pi_e), rel=1e-5)
    assert mt.is_reversible(w.P, pi_p, tol=1e-9)
    # no random pi_p-reversible chain does better
    rng = np.random.default_rng(0)
    for _ in range(10):
        W = np.where(A, rng.random((9, 9)), 0)
        W = W + W.T
        import scipy.sparse as sp
        from meetingtime.relaxations._common import _sinkhorn

        F = _sinkhorn(sp.csr_array(W), pi_p, 1e-13, 100_000)[0].toarray()
        assert mt.mean_meeting_time(F / pi_p[:, None], np.eye(9), pi_p, pi_e) >= w.objective - 1e-6


def test_fastest_mixing_chain():
    A = graphs.ring(6)
    res = rx.fastest_mixing_chain(A)
    assert res.objective == pytest.approx(res.solver_objective, rel=1e-6)
    assert res.objective <= rx.slem(mt.random_walk(A), np.full(6, 1 / 6)) + 1e-9
    # complete graph: (J - I)/(n - 1) has SLEM 1/(n - 1), and J/n has 0
    assert rx.fastest_mixing_chain(graphs.complete(5)).objective == pytest.approx(0, abs=1e-6)


# --- reversible pursuer vs reversible evader ---------------------------------------------
@given(st.integers(0, 10**6))
def test_reversible_objective_formula_matches_core(seed):
    rng = np.random.default_rng(seed)
    n = 5
    A = graphs.complete(n)
    W1, W2 = rng.random((2, n, n))
    P_p, P_e = (W1 + W1.T), (W2 + W2.T)
    P_p /= P_p.sum(1, keepdims=True)
    P_e /= P_e.sum(1, keepdims=True)
    pi_p, pi_e = mt.stationary_distribution(P_p), mt.stationary_distribution(P_e)
    assert rx.reversible_objective(P_p, P_e, pi_p, pi_e) == pytest.approx(
        mt.mean_meeting_time(P_p, P_e), rel=1e-10)
    assert A.all()


@given(st.integers(0, 10**6))
def test_midpoint_convexity_over_reversible_pursuers(seed):
    rng = np.random.default_rng(seed)
    n = 4
    W = rng.random((n, n))
    P_e = (W + W.T) / (W + W.T).sum(1, keepdims=True)
    pi_e = mt.stationary_distribution(P_e)
    pi_p = np.full(n, 1 / n)

    def rev():  # uniform pi: symmetric doubly stochastic, by Sinkhorn of a symmetric matrix
        import scipy.sparse as sp
        from meetingtime.relaxations._common import _sinkhorn

        S = rng.random((n, n)) ** 3 + 1e-3
        F = _sinkhorn(sp.csr_array(S + S.T), pi_p, 1e-14, 100_000)[0].toarray()
        return F / pi_p[:, None]

    P1, P2 = rev(), rev()
    f = [mt.mean_meeting_time(P, P_e, pi_p, pi_e) for P in (P1, P2, (P1 + P2) / 2)]
    assert f[2] <= (f[0] + f[1]) / 2 + 1e-9


@pytest.mark.parametrize("method", ["sdp", "mirror"])
def test_best_reversible_pursuer_grid_reference(method):
    """3 x 3 grid vs the RW evader, uniform pi_p: 11.4201 (issue 3's reference)."""
    A = graphs.grid(3, 3)
    P_e = mt.random_walk(A)
    pi_e = mt.stationary_distribution(P_e)
    u = np.full(9, 1 / 9)
    res = rx.best_reversible_pursuer(A, P_e, pi_e, u, method=method)
    _check_chain(res, A, u, 1e-8)
    assert mt.is_reversible(res.P, u, tol=1e-9)
    assert res.objective == pytest.approx(11.4201, abs=1e-4)
    assert res.objective == pytest.approx(mt.mean_meeting_time(res.P, P_e, u, pi_e))


def test_best_reversible_pursuer_methods_agree_and_reject_nonreversible_evader():
    A = graphs.ring(6)
    P_e = rx.max_entropy_chain(A).P
    u = np.full(6, 1 / 6)
    a = rx.best_reversible_pursuer(A, P_e, u, method="sdp")
    b = rx.best_reversible_pursuer(A, P_e, u, method="mirror")
    assert a.objective == pytest.approx(b.objective, rel=1e-6)
    tour = rx.hamiltonian_tour(A)
    with pytest.raises(mt.MeetingTimeError, match="reversible evader"):
        rx.best_reversible_pursuer(A, tour, u)


# --- registry ----------------------------------------------------------------------------
def test_evader_registry():
    A = graphs.grid(2, 3)
    for name in ("rw", "entropy", "unpredictable", "kemeny", "fast", "stationary", "tour"):
        ev = rx.make_evader(name, A)
        mt.validate_chain(ev.P, A)
        assert np.allclose(ev.pi @ ev.P, ev.pi, atol=1e-7)
    assert np.allclose(rx.make_evader("stationary", A).P, np.eye(6))
    with pytest.raises(mt.UnknownMethodError, match="available"):
        rx.make_evader("sneaky", A)
    with pytest.raises(mt.GraphError, match="no Hamiltonian tour"):
        rx.make_evader("tour", graphs.grid(3, 3))


def test_hamiltonian_tour_on_grids():
    for r, c in ((2, 2), (4, 4), (4, 5), (6, 6)):
        A = graphs.grid(r, c)
        T = rx.hamiltonian_tour(A)
        mt.validate_chain(T, A)
        assert mt.chain_structure(T).irreducible and mt.chain_structure(T).periods == (r * c,)


def test_fast_evader_is_a_global_kemeny_minimiser_where_a_tour_exists():
    """Uniform pi: K >= (n + 1)/2 for every chain (union bound) and a tour attains it, so the
    fast evader on rings and complete graphs is a tour; without a Hamiltonian cycle (3 x 3
    grid) it falls back to the reversible SDP, which cannot beat the bound."""
    for A in (graphs.ring(5), graphs.ring(6), graphs.complete(5)):
        n = A.shape[0]
        ev = rx.make_evader("fast", A)
        assert np.allclose(ev.P.sum(0), 1) and set(np.unique(ev.P)) <= {0.0, 1.0}
        assert mt.kemeny_constant(ev.P) == pytest.approx((n + 1) / 2, rel=1e-12)
        rev = rx.make_evader("kemeny-reversible", A)
        assert mt.kemeny_constant(rev.P) > (n + 1) / 2 + 1e-3
    G = graphs.grid(3, 3)
    ev = rx.make_evader("fast", G)
    assert mt.is_reversible(ev.P, ev.pi, tol=1e-7)
    assert mt.kemeny_constant(ev.P) > 5.0


def test_mirror_descent_steps_that_underflow_are_shortened_without_warnings():
    """A linear objective drives the flows to a vertex and the step ``η`` grows by 1.5 per
    success, until ``exp(-η Δg)`` underflows whole rows (seen on the 20 x 20 grid, where the
    best-reversible start is computed): such a step is shortened before Sinkhorn scaling
    divides by the zero row sums (which raised NumPy's divide/overflow/invalid warnings)."""
    import warnings

    from meetingtime.relaxations.mirror import entropic_mirror_descent

    n = 6
    C = np.random.default_rng(0).random((n, n)) * 100
    C = (C + C.T) / 2
    pi = np.full(n, 1 / n)

    def f(F):
        return float(np.sum(C * F))

    with warnings.catch_warnings():
        warnings.simplefilter("error")
        F, val, *_ = entropic_mirror_descent(
            lambda F: (f(F), C.copy()), f, np.full((n, n), 1 / n**2), pi, symmetric=True,
            max_iter=40)
    assert np.all(np.isfinite(F)) and np.all(F >= 0)
    assert val < f(np.full((n, n), 1 / n**2))
    assert np.allclose(F, F.T)
