"""The contracts of the core's doors, stated as properties (written against the mutants
that survived the rest of the suite: ``meetingtime bench run --suite mutation``).

- every error about an argument names it (``P_p``, ``P_e``, ``pi_p``, ``pi_e``, ``start``);
- boundaries: the smallest legal value is accepted, the first illegal one refused;
- sparse and integer inputs give what dense float inputs give;
- the capture curve sums to the meeting time: ``E[T] = sum_{t >= 0} P(T > t)``;
- options and methods reach the solver (a misspelt one is refused, not ignored);
- solve statistics count what happened.
"""

from __future__ import annotations

import itertools

import numpy as np
import pytest
import scipy.sparse as sp

import meetingtime as mt
from meetingtime.chains import random_walk
from meetingtime.graphs import ring
from meetingtime.linsolve.stein import HalfSchurStein, SteinPreconditioner, spectral_basis
from meetingtime.problem import _balance_newton, _balance_sinkhorn, balance_flows
from meetingtime.reduction import gth_ldu, gth_stationary, reduction_hitting_times
from meetingtime.symmetry import (
    class_members,
    landscape_symmetries,
    relabellings,
    symmetry_classes,
)

P3 = np.array([[0.5, 0.3, 0.2], [0.1, 0.6, 0.3], [0.3, 0.3, 0.4]])
Q3 = np.array([[0.2, 0.4, 0.4], [0.5, 0.25, 0.25], [0.3, 0.5, 0.2]])


def _bad(P: np.ndarray) -> np.ndarray:
    B = P.copy()
    B[1] *= 0.5
    return B


def _stationary(P):
    return mt.stationary_distribution(P)


CHAIN_DOORS = {
    "meeting_times": lambda P, Q: mt.meeting_times(P, Q),
    "mean_meeting_time": lambda P, Q: mt.mean_meeting_time(P, Q),
    "mean_meeting_time_grad": lambda P, Q: mt.mean_meeting_time_grad(
        P, Q, np.full(3, 1 / 3), np.full(3, 1 / 3)),
    "mean_meeting_time_hvp": lambda P, Q: mt.mean_meeting_time_hvp(
        P, Q, np.full(3, 1 / 3), np.full(3, 1 / 3), np.zeros((3, 3))),
    "simulate_meeting": lambda P, Q: mt.simulate_meeting(P, Q, 0, 1, 5, 0),
    "capture_probability": lambda P, Q: mt.capture_probability(P, Q, 3),
}


@pytest.mark.parametrize("door", sorted(CHAIN_DOORS))
@pytest.mark.parametrize("which", ["P_p", "P_e"])
def test_an_invalid_chain_is_refused_by_its_name(door, which):
    P, Q = (_bad(P3), Q3) if which == "P_p" else (P3, _bad(Q3))
    with pytest.raises(mt.InvalidChainError, match=rf"\b{which}\b"):
        CHAIN_DOORS[door](P, Q)


@pytest.mark.parametrize("door", ["meeting_times", "simulate_meeting", "capture_probability",
                                  "mean_meeting_time"])
def test_chains_of_different_sizes_are_refused(door):
    with pytest.raises(mt.DimensionMismatchError):
        CHAIN_DOORS[door](P3, random_walk(ring(4)))


GRAD_DOORS = {
    "grad": lambda pi_p, pi_e: mt.mean_meeting_time_grad(P3, Q3, pi_p, pi_e),
    "hvp": lambda pi_p, pi_e: mt.mean_meeting_time_hvp(P3, Q3, pi_p, pi_e, np.zeros((3, 3))),
}


@pytest.mark.parametrize("door", sorted(GRAD_DOORS))
@pytest.mark.parametrize("which", ["pi_p", "pi_e"])
def test_a_distribution_that_is_not_stationary_for_its_chain_is_refused_by_name(door, which):
    pi = {"pi_p": _stationary(P3), "pi_e": _stationary(Q3)}
    pi[which] = np.array([0.5, 0.25, 0.25])  # a distribution, stationary for neither chain
    with pytest.raises(mt.InvalidDistributionError, match=rf"\b{which}\b"):
        GRAD_DOORS[door](pi["pi_p"], pi["pi_e"])


@pytest.mark.parametrize("door", sorted(GRAD_DOORS))
def test_the_method_and_its_options_reach_the_solver(door):
    pi_p, pi_e = _stationary(P3), _stationary(Q3)
    f = {"grad": mt.mean_meeting_time_grad,
         "hvp": lambda *a, **k: mt.mean_meeting_time_hvp(*a[:4], np.eye(3), *a[4:], **k)}[door]
    with pytest.raises(mt.UnknownMethodError):
        f(P3, Q3, pi_p, pi_e, "no-such-method")
    with pytest.raises(mt.InvalidOptionError):
        f(P3, Q3, pi_p, pi_e, "dense", no_such_option=1)


def test_gradient_and_hvp_of_sparse_and_dense_chains_agree():
    pi_p, pi_e = _stationary(P3), _stationary(Q3)
    D = np.array([[0.1, -0.1, 0.0], [0.0, 0.2, -0.2], [-0.05, 0.0, 0.05]])
    f, g = mt.mean_meeting_time_grad(P3, Q3, pi_p, pi_e)
    fs, gs = mt.mean_meeting_time_grad(sp.csr_array(P3), sp.csr_array(Q3), pi_p, pi_e)
    assert fs == pytest.approx(f, rel=1e-12)
    np.testing.assert_allclose(gs, g, rtol=1e-10, atol=1e-12)
    h = mt.mean_meeting_time_hvp(P3, Q3, pi_p, pi_e, D)
    for Pp, Pe in [(sp.csr_array(P3), Q3), (P3, sp.csr_array(Q3)),
                   (sp.csr_array(P3), sp.csr_array(Q3))]:
        np.testing.assert_allclose(np.asarray(mt.mean_meeting_time_hvp(Pp, Pe, pi_p, pi_e, D)),
                                   h, rtol=1e-10, atol=1e-12)


def test_an_integer_direction_gives_the_hvp_of_its_float_copy():
    pi_p, pi_e = _stationary(P3), _stationary(Q3)
    D = np.array([[1, -1, 0], [0, 1, -1], [-1, 0, 1]])
    np.testing.assert_allclose(mt.mean_meeting_time_hvp(P3, Q3, pi_p, pi_e, D),
                               mt.mean_meeting_time_hvp(P3, Q3, pi_p, pi_e, D.astype(float)),
                               rtol=1e-12, atol=1e-12)


# --- the capture curve ------------------------------------------------------------------

def test_the_capture_curve_sums_to_the_meeting_time():
    """``E[T] = sum_{t >= 0} P(T > t) = 1 + sum_{t >= 1} (1 - F(t))``, from a start pair and
    from the stationary start."""
    M = mt.meeting_times(P3, Q3)
    F = mt.capture_probability(P3, Q3, 400, start=(0, 2))
    assert 1 + np.sum(1 - F) == pytest.approx(M[0, 2], rel=1e-10)
    F = mt.capture_probability(P3, Q3, 400)
    assert 1 + np.sum(1 - F) == pytest.approx(mt.mean_meeting_time(P3, Q3), rel=1e-10)


def test_the_first_step_of_the_capture_curve_is_the_chance_of_landing_together():
    """``P(T = 1 | i, j) = sum_k P_p[i, k] P_e[j, k]``; ``P(T <= 2)`` adds the second step."""
    F = mt.capture_probability(P3, Q3, 2, start=(1, 2))
    p1 = float(P3[1] @ Q3[2])
    X = np.outer(P3[1], Q3[2])
    np.fill_diagonal(X, 0.0)
    p2 = float(np.trace(P3.T @ X @ Q3))
    assert F[0] == pytest.approx(p1, rel=1e-14)
    assert F[1] == pytest.approx(p1 + p2, rel=1e-14)


def test_the_capture_curve_starts_from_a_distribution_over_pairs():
    X = np.zeros((3, 3))
    X[0, 2] = X[1, 0] = 0.5
    F = mt.capture_probability(P3, Q3, 5, start=X)
    half = 0.5 * (mt.capture_probability(P3, Q3, 5, start=(0, 2))
                  + mt.capture_probability(P3, Q3, 5, start=(1, 0)))
    np.testing.assert_allclose(F, half, rtol=1e-14)


@pytest.mark.parametrize("start", [(3, 0), (0, 3), (-1, 0), (0, -1)])
def test_a_start_pair_outside_the_graph_is_refused(start):
    with pytest.raises(mt.MeetingTimeError, match=r"outside 0\.\.2"):
        mt.capture_probability(P3, Q3, 2, start=start)
    with pytest.raises(mt.MeetingTimeError, match=r"outside 0\.\.2"):
        mt.simulate_meeting(P3, Q3, *start, runs=2, seed=0)


@pytest.mark.parametrize("start", [(0, 0), (2, 2), (0, 2), (2, 0)])
def test_every_start_pair_inside_the_graph_is_accepted(start):
    assert mt.capture_probability(P3, Q3, 1, start=start).shape == (1,)
    assert mt.simulate_meeting(P3, Q3, *start, runs=1, seed=0).times.shape == (1,)


@pytest.mark.parametrize("X", [np.full((3, 3), 1 / 8), -np.eye(3) / 3 + np.full((3, 3), 2 / 9),
                               np.zeros((3, 3))])
def test_a_start_that_is_not_a_distribution_over_pairs_is_refused(X):
    with pytest.raises(mt.InvalidDistributionError, match="start"):
        mt.capture_probability(P3, Q3, 2, start=X)


def test_a_start_of_the_wrong_shape_is_refused_and_a_uniform_one_is_accepted():
    with pytest.raises(mt.DimensionMismatchError, match=r"\(3, 3\)"):
        mt.capture_probability(P3, Q3, 2, start=np.full((2, 2), 0.25))
    assert mt.capture_probability(P3, Q3, 2, start=np.full((3, 3), 1 / 9)).shape == (2,)


@pytest.mark.parametrize("horizon", [0, -1, 2.0, True])
def test_a_horizon_that_is_not_a_positive_integer_is_refused(horizon):
    with pytest.raises(mt.InvalidOptionError, match="horizon"):
        mt.capture_probability(P3, Q3, horizon)


def test_a_horizon_of_one_is_accepted():
    assert mt.capture_probability(P3, Q3, 1).shape == (1,)


# --- Monte Carlo --------------------------------------------------------------------------

def test_simulation_is_reproducible_by_its_seed_and_varies_with_it():
    a = mt.simulate_meeting(P3, Q3, 0, 1, 200, seed=7).times
    b = mt.simulate_meeting(P3, Q3, 0, 1, 200, seed=7).times
    c = mt.simulate_meeting(P3, Q3, 0, 1, 200, seed=8).times
    np.testing.assert_array_equal(a, b)
    assert not np.array_equal(a, c)


def test_one_run_is_accepted_and_none_refused():
    assert mt.simulate_meeting(P3, Q3, 0, 1, runs=1, seed=0).times.size == 1
    with pytest.raises(mt.MeetingTimeError, match="runs"):
        mt.simulate_meeting(P3, Q3, 0, 1, runs=0, seed=0)


def test_a_sparse_chain_simulates_as_its_dense_copy():
    a = mt.simulate_meeting(sp.csr_array(P3), sp.csr_array(Q3), 0, 1, 50, seed=3)
    b = mt.simulate_meeting(P3, Q3, 0, 1, 50, seed=3)
    np.testing.assert_array_equal(a.times, b.times)


def test_the_simulation_result_records_its_step_limit_and_censors_beyond_it():
    """The 2-cycle from (0, 1): the walkers swap places for ever and never meet."""
    swap = np.array([[0.0, 1.0], [1.0, 0.0]])
    r = mt.simulate_meeting(swap, swap, 0, 1, runs=4, seed=0, max_steps=25)
    assert r.max_steps == 25 and r.censored == 4 and r.stderr == np.inf
    stay = np.eye(2)
    r = mt.simulate_meeting(stay, swap, 0, 1, runs=3, seed=0, max_steps=1)
    np.testing.assert_array_equal(r.times, [1.0, 1.0, 1.0])  # met at the last step allowed


def test_the_confidence_interval_is_mean_plus_minus_z_standard_errors():
    r = mt.SimulationResult(np.array([1.0, 2.0, 4.0, 9.0]), 100)
    se = np.std([1.0, 2.0, 4.0, 9.0], ddof=1) / 2.0
    lo, hi = r.confidence_interval(2.0)
    assert lo == pytest.approx(4.0 - 2.0 * se) and hi == pytest.approx(4.0 + 2.0 * se)
    lo, hi = r.confidence_interval()
    assert hi - lo == pytest.approx(2 * 3.29 * se)


# --- the linear systems -------------------------------------------------------------------

SWAP3 = np.roll(np.eye(3), 1, axis=1)  # a 3-cycle: with itself, pairs apart never meet
SYSTEM_PAIRS = {"positive": (P3, Q3), "never-meeting": (SWAP3, SWAP3),
                "sparse": (sp.csr_array(P3), sp.csr_array(Q3))}


def _stack(k: int) -> np.ndarray:
    rng = np.random.default_rng(k)
    return rng.integers(-3, 4, size=(k, 3, 3))


@pytest.mark.parametrize("method", ["dense", "sparse", "krylov"])
@pytest.mark.parametrize("pair", sorted(SYSTEM_PAIRS))
def test_every_solve_of_an_integer_right_hand_side_is_the_solve_of_its_float_copy(method, pair):
    """The forward, adjoint and stacked solves are linear maps of the right-hand side: an
    integer array is the float array of the same entries, and a stack is its solves."""
    P, Q = SYSTEM_PAIRS[pair]
    s = mt.meeting_system(P, Q, method)
    fin = s.finite
    for C in _stack(2):
        C = np.where(fin, C, 0)
        np.testing.assert_allclose(s.solve(C), s.solve(C.astype(float)), rtol=1e-9, atol=1e-9)
        np.testing.assert_allclose(s.solve_adjoint(C), s.solve_adjoint(C.astype(float)),
                                   rtol=1e-9, atol=1e-9)
        X = s.solve(C.astype(float))
        np.testing.assert_allclose(np.where(fin, s.apply(X), 0), C, atol=1e-8)
    for k in (3, 6):
        Cs = np.where(fin, _stack(k), 0)
        np.testing.assert_allclose(s.solve_many(Cs),
                                   np.stack([s.solve(C.astype(float)) for C in Cs]),
                                   rtol=1e-8, atol=1e-8)


@pytest.mark.parametrize("method", ["dense", "sparse", "krylov"])
def test_solve_statistics_count_what_was_solved(method):
    s = mt.meeting_system(P3, Q3, method)
    C = np.ones((3, 3))
    s.solve(C)
    t1 = s.stats.solve_seconds
    it1 = s.stats.iterations
    s.solve(C)
    s.solve_adjoint(C)
    s.solve_adjoint(C)
    t2 = s.stats.solve_seconds
    s.solve_many(np.stack([C] * 6))
    assert s.stats.solves == 8 and s.stats.adjoint_solves == 2
    assert 0 < t1 < t2 < s.stats.solve_seconds
    if method == "krylov":
        assert 0 < it1 < s.stats.iterations


def test_the_relative_residual_divides_by_the_norm_of_the_solution():
    s = mt.meeting_system(P3, Q3, "dense")
    X = 1e-3 * np.arange(9.0).reshape(3, 3)
    assert s.residual(X, s.apply(X)) == 0.0
    assert s.residual(X, np.zeros((3, 3))) == pytest.approx(
        np.linalg.norm(s.apply(X)) / np.linalg.norm(X), rel=1e-12)


# --- the deflated Stein operator (the Krylov method's preconditioner) ----------------------



def _chains7():
    rng = np.random.default_rng(11)
    W = rng.random((7, 7)) * (rng.random((7, 7)) < 0.6) + np.roll(np.eye(7), 1, axis=1)
    general = W / W.sum(axis=1, keepdims=True)
    S = rng.random((7, 7))
    reversible = (S + S.T) / (S + S.T).sum(axis=1, keepdims=True)
    tour = np.roll(np.eye(7), 1, axis=1)  # complex eigenvalues, several unit products
    return {"general": general, "reversible": reversible, "tour": tour}


STEIN_CASES = [("general", "reversible", "auto"), ("reversible", "reversible", "symmetric"),
               ("general", "general", "eig"), ("tour", "general", "eig"),
               ("tour", "tour", "eig"), ("general", "reversible", "schur"),
               ("tour", "tour", "schur")]


def _check_inverse_pair(forward, inverse, forward_adj, inverse_adj, n, seed=0):
    rng = np.random.default_rng(seed)
    X, Y = rng.standard_normal((n, n)), rng.standard_normal((n, n))
    np.testing.assert_allclose(inverse(forward(X)), X, rtol=1e-8, atol=1e-8)
    np.testing.assert_allclose(forward(inverse(X)), X, rtol=1e-8, atol=1e-8)
    np.testing.assert_allclose(inverse_adj(forward_adj(X)), X, rtol=1e-8, atol=1e-8)
    assert np.sum(forward(X) * Y) == pytest.approx(np.sum(X * forward_adj(Y)), rel=1e-9)
    assert np.sum(inverse(X) * Y) == pytest.approx(np.sum(X * inverse_adj(Y)), rel=1e-9)


@pytest.mark.parametrize("p,q,kind", STEIN_CASES)
def test_the_deflated_stein_operator_is_the_stein_operator_plus_its_deflation(p, q, kind):
    """``G(X) = X - P X Q^T + (rank n_deflated)``; ``G^{-1}`` inverts it exactly, and the
    adjoints are adjoint, in every decomposition."""
    ch = _chains7()
    P, Q = ch[p], ch[q]
    pre = SteinPreconditioner(P, Q, kind=kind)
    assert pre.kind == (kind if kind != "auto" else "eig")
    assert pre.n_deflated >= 1
    _check_inverse_pair(pre.forward, pre.inverse, pre.forward_adjoint, pre.inverse_adjoint, 7)
    X = np.random.default_rng(1).standard_normal((7, 7))
    s = np.linalg.svd(pre.forward(X) - (X - P @ X @ Q.T), compute_uv=False)
    assert int((s > 1e-9 * s[0]).sum()) <= pre.n_deflated and s[0] > 1e-6


@pytest.mark.parametrize("block", [2, 3, 48])
@pytest.mark.parametrize("p,q", [("general", "reversible"), ("tour", "general")])
def test_the_half_schur_operator_inverts_in_blocks_of_any_size(p, q, block):
    """The Schur side in blocks of ``block`` rows (``block`` >= n is one block)."""
    ch = _chains7()
    P, Q = ch[p], ch[q]
    half = HalfSchurStein(P, spectral_basis(Q), block=block)
    _check_inverse_pair(half.forward, half.inverse, half.forward_adjoint, half.inverse_adjoint,
                        7, seed=block)
    X = np.random.default_rng(2).standard_normal((7, 7))
    s = np.linalg.svd(half.forward(X) - (X - P @ X @ Q.T), compute_uv=False)
    assert int((s > 1e-9 * s[0]).sum()) <= half.n_deflated


def test_a_pursuer_without_a_basis_takes_the_half_schur_operator():
    """A defective pursuer (a Jordan block at 0: a path into a lazy end) against a
    reversible evader."""
    P = np.array([[0, 1, 0, 0], [0, 0, 1, 0], [0, 0, 0, 1], [0, 0, 0.5, 0.5]])
    Q = random_walk(ring(4))
    assert spectral_basis(P) is None and spectral_basis(Q) is not None
    pre = SteinPreconditioner(P, Q)
    assert pre.kind == "half-schur"
    _check_inverse_pair(pre.forward, pre.inverse, pre.forward_adjoint, pre.inverse_adjoint, 4)
    pre = SteinPreconditioner(Q, P)  # the Schur side second: the transposed form
    assert pre.kind == "half-schur"
    _check_inverse_pair(pre.forward, pre.inverse, pre.forward_adjoint, pre.inverse_adjoint, 4)


# --- hitting times, the Kemeny constant, state reduction ------------------------------------



@pytest.mark.parametrize("method", ["reduction", "fundamental", "meeting", "auto"])
def test_every_hitting_time_method_gives_the_first_passage_equations(method):
    """``H = 1 1^T + P (H - Diag(H))`` with ``H_jj = 1 / π_j`` (Kac), for each method on a
    well-conditioned chain, dense and sparse."""
    for P in (P3, sp.csr_array(P3)):
        H = mt.hitting_times(P, method=method)
        Pd = P3
        np.testing.assert_allclose(H, 1 + Pd @ (H - np.diag(np.diag(H))), rtol=1e-10)
        np.testing.assert_allclose(np.diag(H), 1 / _stationary(P3), rtol=1e-10)


def test_the_meeting_method_is_taken_when_asked_for_by_name():
    """Asked for by name, ``"meeting"`` solves the corollary's system (a chain whose
    other methods would refuse it: reducible) and agrees with them where all apply."""
    A = np.array([[0.5, 0.5, 0.0], [0.0, 0.5, 0.5], [0.0, 0.0, 1.0]])  # absorbing at 2
    H = mt.hitting_times(A, method="meeting")
    assert np.isinf(H[2, 0]) and H[0, 2] == pytest.approx(4.0)
    with pytest.raises(mt.InvalidChainError, match="irreducible"):
        mt.hitting_times(A, method="reduction")
    with pytest.raises(mt.InvalidChainError, match="irreducible"):
        mt.hitting_times(A, method="fundamental")
    with pytest.raises(mt.UnknownMethodError):
        mt.hitting_times(P3, method="no-such-method")


def test_the_kemeny_constant_takes_a_given_stationary_distribution_and_checks_it():
    pi = _stationary(P3)
    K = mt.kemeny_constant(P3)
    assert mt.kemeny_constant(P3, pi) == pytest.approx(K, rel=1e-12)
    assert mt.kemeny_constant(P3, pi, method="fundamental") == pytest.approx(K, rel=1e-10)
    with pytest.raises(mt.UnknownMethodError):
        mt.kemeny_constant(P3, method="no-such-method")
    with pytest.raises(mt.InvalidDistributionError, match="stationary"):
        mt.kemeny_constant(P3, np.array([0.5, 0.25, 0.25]))
    # two absorbing classes: pi picks one, and the constant is that class's (= 1)
    two = np.array([[1.0, 0.0, 0.0], [0.25, 0.5, 0.25], [0.0, 0.0, 1.0]])
    assert mt.kemeny_constant(two, np.array([1.0, 0.0, 0.0])) == pytest.approx(1.0)


def test_state_reduction_takes_integer_weights():
    """Counts are weights: an integer cycle is the float cycle (H of a 4-cycle: 4 on the
    diagonal, ``(j - i) mod 4`` off it)."""
    C = np.roll(np.eye(4, dtype=int), 1, axis=1)
    H = reduction_hitting_times(C)
    expect = (np.arange(4)[None, :] - np.arange(4)[:, None]) % 4
    np.testing.assert_allclose(H, np.where(expect == 0, 4, expect))
    np.testing.assert_allclose(gth_stationary(C), np.full(4, 0.25))
    W = np.array([[5, 1, 2], [1, 7, 0], [3, 1, 9]])
    exit = np.array([1, 2, 1])
    Wf, d = gth_ldu(W, exit)
    Wg, dg = gth_ldu(W.astype(float), exit.astype(float))
    np.testing.assert_allclose(d, dg)
    np.testing.assert_allclose(np.tril(Wf, -1) + np.triu(Wf, 1),
                               np.tril(Wg, -1) + np.triu(Wg, 1))


def test_gth_factors_multiply_back_to_the_matrix():
    """``I - W~ = L D U`` for the substochastic block ``W~ = W / (exit + row sums)``, read
    as ``D~ - W = L D U`` in weights: ``D~`` the rows' total mass."""
    rng = np.random.default_rng(5)
    W = rng.random((5, 5))
    np.fill_diagonal(W, 0.0)
    exit = rng.random(5)
    Wp, d = gth_ldu(W, exit)
    L = np.eye(5) - np.tril(Wp, -1) / d[None, :]
    U = np.eye(5) - np.triu(Wp, 1) / d[:, None]
    np.testing.assert_allclose(L @ np.diag(d) @ U, np.diag(exit + W.sum(axis=1)) - W,
                               rtol=1e-12, atol=1e-12)


@pytest.mark.parametrize("door", ["meeting_times", "solve_meeting_times", "meeting_system"])
def test_options_reach_the_method(door):
    f = getattr(mt, door)
    with pytest.raises(mt.InvalidOptionError):
        f(P3, Q3, "dense", no_such_option=1)
    with pytest.raises(mt.UnknownMethodError):
        f(P3, Q3, "no-such-method")


# --- the pursuer problem: evaluation, verification, counters ------------------------------



def _ring_problem(n: int = 5, **kw) -> mt.PursuerProblem:
    A = ring(n)
    Q = random_walk(A)
    pi = _stationary(Q)
    return mt.PursuerProblem(A, Q, pi, pi, **kw)


def _tour(n: int = 5) -> np.ndarray:
    return np.roll(np.eye(n), 1, axis=1)


def test_verify_measures_each_violation_and_recomputes_the_objective():
    prob = _ring_problem()
    T = _tour()
    v = prob.verify(T)
    assert v.feasible and v.message == ""
    assert v.objective == pytest.approx(mt.mean_meeting_time(T, prob.P_e, prob.pi_p, prob.pi_e),
                                        rel=1e-12)
    assert v.residuals == {"row_sum": 0.0, "stationarity": 0.0, "negativity": 0.0,
                           "off_graph": 0.0}
    bad = T.copy()
    bad[0, 1], bad[0, 0] = 0.9, 0.1 - 0.3  # a negative self-loop; row 0 sums to 0.7
    bad[0, 2] = 0.0
    v = prob.verify(bad)
    assert not v.feasible
    assert v.residuals["row_sum"] == pytest.approx(0.3)
    assert v.residuals["negativity"] == pytest.approx(0.2)
    assert v.residuals["stationarity"] == pytest.approx(
        np.abs(prob.pi_p @ bad - prob.pi_p).max())
    assert "row_sum" in v.message and "negativity" in v.message
    off = T.copy()
    off[0, 1], off[0, 3] = 0.75, 0.25  # 0 -> 3 is not an edge of the 5-ring
    v = prob.verify(off)
    assert not v.feasible and v.residuals["off_graph"] == 0.25 and "off_graph" in v.message


def test_verify_accepts_violations_up_to_its_tolerance_and_a_sparse_chain():
    prob = _ring_problem()
    T = _tour() * (1 + 1e-9)
    assert prob.verify(T, tol=2e-9).feasible
    assert not prob.verify(T, tol=5e-10).feasible
    assert prob.verify(sp.csr_array(_tour())).feasible
    for method in ("dense", "krylov"):
        assert prob.verify(_tour(), method=method).objective == pytest.approx(
            prob.verify(_tour()).objective, rel=1e-9)


@pytest.mark.parametrize("P, text", [(np.eye(4), "shape"), (np.full((5, 5), np.nan), "finite"),
                                     (np.zeros((5, 5)), "no mass")])
def test_verify_refuses_what_is_not_a_chain_of_the_graph(P, text):
    v = _ring_problem().verify(P)
    assert not v.feasible and np.isnan(v.objective) and text in v.message


def test_feasibility_reports_the_full_constraint_set():
    prob = _ring_problem()
    x = prob.from_matrix(_tour())
    assert prob.feasibility(x) == {"row_sum": 0.0, "stationarity": 0.0, "negativity": 0.0}
    y = x * 0.5
    y[0] = -0.1
    f = prob.feasibility(y)
    assert f["negativity"] == pytest.approx(0.1)
    assert f["row_sum"] == pytest.approx(np.abs(prob.to_matrix(y).sum(1) - 1).max())
    A, b = prob.constraints()
    assert A.shape == (2 * prob.n - 1, prob.m)
    np.testing.assert_allclose(A @ x, b, atol=1e-15)


def test_counters_count_evaluations():
    prob = _ring_problem()
    x = prob.from_matrix(0.5 * _tour() + 0.5 * random_walk(ring(5)))
    prob.objective(x)
    prob.objective(x)
    prob.value_and_gradient(x)
    prob.hvp(x, np.ones_like(x))
    prob.hvp(x, np.ones_like(x))
    c = prob.counters
    assert (c.f, c.grad, c.hvp) == (2, 1, 2) and c.seconds > 0
    prob.value_and_gradient(x)
    assert (c.f, c.grad, c.hvp) == (2, 2, 2)


def test_an_integer_point_evaluates_as_its_float_copy():
    """A deterministic tour is a 0/1 point: integer arrays are accepted as they are."""
    prob = _ring_problem()
    x = prob.from_matrix(0.5 * _tour() + 0.5 * random_walk(ring(5)))
    xi = prob.from_matrix(_tour()).astype(int)
    xf = xi.astype(float)
    assert prob.objective(xi) == prob.objective(xf)
    np.testing.assert_array_equal(prob.gradient(xi), prob.gradient(xf))
    d = np.arange(x.size) % 3 - 1
    np.testing.assert_allclose(prob.hvp(x, d), prob.hvp(x, d.astype(float)), rtol=1e-12)
    np.testing.assert_allclose(prob.meeting_times(xi).M, prob.meeting_times(xf).M)


def test_the_meeting_times_of_a_point_of_infinite_objective_are_solved_on_request():
    """``F = inf`` is decided by a graph search without a solve; ``meeting_times`` then
    solves for the matrix itself (``inf`` on the pairs that never meet)."""
    P = P_e = np.eye(4)  # both stand still: pairs apart stay apart for ever
    prob = mt.PursuerProblem(ring(4), P_e, np.full(4, 0.25), np.full(4, 0.25))
    x = prob.from_matrix(P)
    assert prob.objective(x) == np.inf
    M = prob.meeting_times(x).M
    expect = mt.meeting_times(P, P_e)
    np.testing.assert_array_equal(np.isinf(M), np.isinf(expect))
    np.testing.assert_allclose(M[np.isfinite(M)], expect[np.isfinite(expect)])
    with pytest.raises(mt.MeetingTimeError, match="infinite"):
        prob.hvp(x, np.ones_like(x))
    value, grad = prob.value_and_gradient(x)
    assert value == np.inf and grad.dtype == np.float64 and np.isnan(grad).all()


def test_from_matrix_refuses_mass_off_the_graph_and_the_wrong_shape():
    prob = _ring_problem()
    P = _tour()
    P[0, 2] = 1e-11
    with pytest.raises(mt.InvalidChainError, match="not an edge"):
        prob.from_matrix(P)
    P[0, 2] = 1e-13  # rounding is not mass
    assert prob.from_matrix(P).shape == (prob.m,)
    with pytest.raises(mt.DimensionMismatchError):
        prob.from_matrix(np.eye(4))


@pytest.mark.parametrize("kw", [{"eval_rtol": 0.0}, {"eval_rtol": 1.0}, {"eval_rtol": True},
                                {"eval_rtol": "1e-8"}, {"eval_kernel": 1}])
def test_the_problem_refuses_bad_evaluation_options(kw):
    with pytest.raises(mt.InvalidOptionError):
        _ring_problem(**kw)


def test_the_problem_accepts_the_edges_of_the_evaluation_options():
    assert _ring_problem(eval_rtol=0.5, eval_kernel=np.bool_(False)).eval_rtol == 0.5


def test_random_feasible_points_are_feasible_and_seeded():
    prob = _ring_problem(6)
    a, b, c = prob.random_feasible(1), prob.random_feasible(1), prob.random_feasible(2)
    np.testing.assert_array_equal(a, b)
    assert not np.array_equal(a, c)
    assert max(prob.feasibility(a).values()) < 1e-12 and a.min() > 0


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_balanced_flows_have_the_given_marginals_without_warnings(seed):
    """Row and column sums ``pi`` (``F = Π P``, ``P`` stationary for ``pi``), by Sinkhorn
    and by Newton alike, on weights spanning many orders of magnitude."""
    import warnings

    rng = np.random.default_rng(seed)
    A = mt.graphs.grid(3, 3)
    W = np.where(A, rng.random((9, 9)) ** 8 + 1e-12, 0.0)
    pi = rng.random(9) + 0.1
    pi /= pi.sum()
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        F = balance_flows(W, pi)
    np.testing.assert_allclose(F.sum(1), pi, rtol=1e-12)
    np.testing.assert_allclose(F.sum(0), pi, rtol=1e-12)
    assert (F[~A] == 0).all() and (F >= 0).all()


# --- symmetry classes, finiteness on sparse supports, the simulator's step limit -------------

def test_the_classes_of_symmetries_partition_them():
    """On the 6-ring every symmetry is conjugate to exactly one class representative
    (reflections through nodes and through edges, each with and without time reversal);
    given the symmetries and the group, the members are the same."""
    prob = _ring_problem(6)
    syms = landscape_symmetries(prob)
    group = relabellings(prob)
    classes = symmetry_classes(prob)
    def key(s):
        return (s.reversal, tuple(int(u) for u in s.perm))

    members = [[key(m) for m in class_members(prob, c)] for c in classes]
    assert all(key(c) in ms for c, ms in zip(classes, members, strict=True))
    keys = [k for ms in members for k in ms]
    assert sorted(keys) == sorted(key(s) for s in syms)
    assert len(set(keys)) == len(keys) and len(classes) >= 2
    assert [[key(m) for m in class_members(prob, c, syms, group=group)]
            for c in classes] == members


def test_explicit_zeros_of_a_sparse_chain_are_not_edges():
    """A stored zero is no transition: finiteness (and so the meeting times) read the
    support, not the sparsity structure."""
    swap = np.array([[0.0, 1.0], [1.0, 0.0]])
    S = sp.csr_array((np.array([0.0, 1.0, 1.0, 0.0]), np.array([0, 1, 0, 1]),
                      np.array([0, 2, 4])), shape=(2, 2))  # swap, with stored zeros
    np.testing.assert_array_equal(mt.finite_pairs(S, S), mt.finite_pairs(swap, swap))
    assert not mt.finite_pairs(S, S)[0, 1]


def test_the_simulator_stops_at_its_step_limit():
    """The pursuer stays at 2, the evader tours 0 -> 1 -> 2: they meet at t = 2 exactly,
    so a limit of one step censors every run and a limit of two catches every one."""
    stay = np.eye(3)
    tour = np.roll(np.eye(3), 1, axis=1)
    r = mt.simulate_meeting(stay, tour, 2, 0, runs=3, seed=0, max_steps=1)
    assert r.censored == 3
    r = mt.simulate_meeting(stay, tour, 2, 0, runs=3, seed=0, max_steps=2)
    np.testing.assert_array_equal(r.times, [2.0, 2.0, 2.0])


@pytest.mark.parametrize("door", ["simulate_meeting", "capture_probability"])
def test_chains_of_different_sizes_are_refused_with_the_reason(door):
    with pytest.raises(mt.DimensionMismatchError, match="different node counts"):
        CHAIN_DOORS[door](P3, random_walk(ring(4)))


def test_reading_a_sparse_chain_never_changes_it():
    """Every door that reads a sparse chain leaves its data and structure as they were
    (stored zeros included)."""
    def make():
        return sp.csr_array((np.array([0.0, 1.0, 1.0, 0.0]), np.array([0, 1, 0, 1]),
                             np.array([0, 2, 4])), shape=(2, 2))
    for door in (mt.chain_structure, mt.stationary_distribution,
                 lambda S: mt.finite_pairs(S, S), lambda S: mt.meeting_times(S, S),
                 lambda S: mt.hitting_times(S)):
        S = make()
        door(S)
        ref = make()
        for attr in ("data", "indices", "indptr"):
            np.testing.assert_array_equal(getattr(S, attr), getattr(ref, attr))


@pytest.mark.parametrize("cycles, period", [((2,), 2), ((3,), 3), ((2, 4), 2), ((2, 3), 1),
                                            ((4, 6), 2), ((3, 6, 9), 3)])
def test_the_period_is_the_gcd_of_the_cycle_lengths(cycles, period):
    """A flower of cycles through node 0 (no self-loops): the period of the one class is
    the gcd of the petals' lengths, whatever the order the search meets them in."""
    edges, nxt = [], 1
    for L in cycles:
        path = [0, *range(nxt, nxt + L - 1), 0]
        nxt += L - 1
        edges += list(itertools.pairwise(path))
    n = nxt
    P = np.zeros((n, n))
    for u, v in edges:
        P[u, v] = 1.0
    P /= P.sum(axis=1, keepdims=True)
    for Q in (P, P[::-1, ::-1]):  # relabelled: the search starts elsewhere
        assert mt.chain_structure(Q).periods == (period,)


def test_the_capture_curve_never_exceeds_one():
    """The running sum of ``P(T = t)`` can round above 1 (here by 4.4e-16 by t = 400);
    a probability is clipped to 1."""
    P = np.array([[0.21013568681473993, 0.7898643131852602],
                  [0.3624128515027888, 0.6375871484972113]])
    Q = np.array([[0.7320505667298602, 0.2679494332701397],
                  [0.34001385397233885, 0.6599861460276611]])
    F = mt.capture_probability(P, Q, 400)
    assert F.max() == 1.0 and np.all(np.diff(F) >= 0)


# --- the Hessian, the KKT residual's variants, balancing -----------------------------------



def _grid_problem(method: str = "auto") -> mt.PursuerProblem:
    A = mt.graphs.grid(2, 3)
    Q = random_walk(A)
    pi = _stationary(Q)
    return mt.PursuerProblem(A, Q, pi, pi, method=method)


@pytest.mark.parametrize("method", ["dense", "sparse", "krylov"])
def test_the_hessian_is_symmetric_and_its_products_are_the_hvp(method):
    prob = _grid_problem(method)
    x = prob.random_feasible(3)
    H = prob.hessian(x)
    np.testing.assert_allclose(H, H.T, rtol=0, atol=1e-9 * np.abs(H).max())
    rng = np.random.default_rng(0)
    for _ in range(2):
        d = rng.standard_normal(prob.m)
        np.testing.assert_allclose(H @ d, prob.hvp(x, d), rtol=1e-7,
                                   atol=1e-9 * np.abs(H).max() * np.abs(d).max())
    for kw in ({"structured": False}, {"structured": False, "chunk": 1}, {"chunk": 5}):
        np.testing.assert_allclose(prob.hessian(x, **kw), H, rtol=1e-8,
                                   atol=1e-10 * np.abs(H).max())
    assert prob.counters.hvp >= 4 * prob.m


def test_the_hessian_is_undefined_where_the_objective_is_infinite():
    prob = mt.PursuerProblem(ring(4), np.eye(4), np.full(4, 0.25), np.full(4, 0.25))
    with pytest.raises(mt.MeetingTimeError, match="infinite"):
        prob.hessian(prob.from_matrix(np.eye(4)))


def test_every_variant_of_the_kkt_residual_bounds_the_exact_one_from_above():
    """The LP's multipliers minimise the violation; least squares, given multipliers and
    the early acceptance are upper bounds; at the optimal tour (a degenerate vertex, where
    least squares is loose) the LP's residual vanishes for either free-set threshold."""
    prob = _ring_problem()
    x = prob.random_feasible(4)
    exact = prob.kkt_residual(x)
    assert exact > 1e-3
    g = prob.gradient(x)
    assert prob.kkt_residual(x, g) == pytest.approx(exact)
    assert prob.kkt_residual(x, solve_lp=False) >= exact - 1e-12
    lam = np.zeros(2 * prob.n - 1)
    assert prob.kkt_residual(x, multipliers=[lam], solve_lp=False) >= exact - 1e-12
    assert prob.kkt_residual(x, multipliers=[lam]) == pytest.approx(exact)
    assert prob.kkt_residual(x, accept_below=1e-12) == pytest.approx(exact)
    assert exact - 1e-12 <= prob.kkt_residual(x, accept_below=10.0) <= 10.0
    T = prob.from_matrix(_tour())
    for kw in ({}, {"accept_below": 1e-8}, {"free_tols": (1e-9,)}, {"free_tols": (1e-6,)}):
        assert prob.kkt_residual(T, **kw) < 1e-10


def test_the_kkt_residual_is_infinite_where_the_objective_is():
    prob = mt.PursuerProblem(ring(4), np.eye(4), np.full(4, 0.25), np.full(4, 0.25))
    assert prob.kkt_residual(prob.from_matrix(np.eye(4))) == np.inf


def test_least_squares_multipliers_agree_between_the_dense_and_the_sparse_path():
    """The augmented-system path (forced by ``dense_max=0``) gives the same reduced
    gradient on the free set as dense ``lstsq``."""
    prob = _grid_problem()
    x = prob.random_feasible(5)
    x[::4] = 0.0  # some variables at their bound
    g = prob.gradient(prob.random_feasible(5))
    At = prob._constraint_matrices()[2]
    free = x > 1e-9
    dense = prob._least_squares_multipliers(At, g, x)
    sparse = prob._least_squares_multipliers(At, g, x, dense_max=0)
    r_d, r_s = (g - At @ dense)[free], (g - At @ sparse)[free]
    np.testing.assert_allclose(r_s, r_d, rtol=1e-8, atol=1e-10 * np.abs(g).max())


def test_violation_minimising_multipliers_reach_the_lp_optimum():
    """The LP's value is the least ``max_i |min(x_i, r_i)|`` bound: no other multiplier
    (least squares, zero) does better."""
    prob = _grid_problem()
    x = prob.random_feasible(6)
    g = prob.gradient(x)
    At = prob._constraint_matrices()[2]

    def natural(lam):
        return float(np.abs(np.minimum(x, g - At @ lam)).max())

    lp = prob._violation_minimising_multipliers(At, g, x)
    for lam in (prob._least_squares_multipliers(At, g, x), np.zeros(At.shape[1])):
        assert natural(lp) <= natural(lam) + 1e-12


@pytest.mark.parametrize("solver", ["newton", "sinkhorn"])
def test_each_balancing_method_scales_to_the_marginals(solver):
    rng = np.random.default_rng(7)
    A = mt.graphs.grid(3, 3)
    W = np.where(A, rng.random((9, 9)) + 0.1, 0.0)
    pi = rng.random(9) + 0.2
    pi /= pi.sum()
    F = _balance_newton(W, pi, 1e-14) if solver == "newton" else \
        _balance_sinkhorn(W, pi, 1e-14, 100_000)
    np.testing.assert_allclose(F.sum(1), pi, rtol=1e-12)
    np.testing.assert_allclose(F.sum(0), pi, rtol=1e-12)
    np.testing.assert_array_equal(F > 0, W > 0)


def test_sinkhorn_stops_at_its_iteration_limit_and_at_rounding():
    rng = np.random.default_rng(8)
    W = rng.random((5, 5)) + 0.1
    pi = np.full(5, 0.2)
    one = _balance_sinkhorn(W, pi, 0.0, 1)
    np.testing.assert_allclose(one.sum(0), pi, rtol=1e-14)  # a column half-step is exact
    assert np.abs(one.sum(1) / pi - 1).max() > 1e-6
    F = _balance_sinkhorn(W, pi, 0.0, 100_000)  # tol 0: stops at rounding, not the limit
    assert np.abs(F.sum(1) / pi - 1).max() <= 1e-13


@pytest.mark.parametrize("W, pi, error", [
    (np.ones((2, 3)), np.full(2, 0.5), mt.DimensionMismatchError),
    (np.ones((3, 3)), np.full(2, 0.5), mt.DimensionMismatchError),
    (np.ones((2, 2)), np.array([1.0, 0.0]), mt.InvalidDistributionError),
    (np.ones((2, 2)), np.array([np.inf, 0.5]), mt.InvalidDistributionError),
    (np.ones((2, 2)), np.array([np.nan, 0.5]), mt.InvalidDistributionError),
    (np.array([[1.0, -1.0], [1.0, 1.0]]), np.full(2, 0.5), mt.InvalidChainError),
    (np.array([[1.0, np.nan], [1.0, 1.0]]), np.full(2, 0.5), mt.InvalidChainError),
    (np.array([[1.0, np.inf], [1.0, 1.0]]), np.full(2, 0.5), mt.InvalidChainError),
    (np.array([[1.0, 1.0], [0.0, 0.0]]), np.full(2, 0.5), mt.InvalidChainError),
    (np.array([[1.0, 0.0], [1.0, 0.0]]), np.full(2, 0.5), mt.InvalidChainError),
])
def test_balance_flows_refuses_what_cannot_be_balanced(W, pi, error):
    with pytest.raises(error, match="balance_flows"):
        balance_flows(W, pi)


def test_class_members_use_the_symmetries_group_and_limit_they_are_given():
    """Given only the identity as the group, a symmetry is conjugate to itself alone;
    given a subset of the symmetries, members come from that subset; a limit of one
    relabelling is that group."""
    prob = _ring_problem(6)
    syms = landscape_symmetries(prob)
    rep = max(symmetry_classes(prob), key=lambda c: len(class_members(prob, c)))
    ident = [np.arange(6)]

    def keys(ms):
        return sorted((m.reversal, tuple(int(u) for u in m.perm)) for m in ms)

    own = keys([rep])
    assert keys(class_members(prob, rep, syms, group=ident)) == own
    assert keys(class_members(prob, rep, syms, limit=1)) == own  # the group: the identity
    full = class_members(prob, rep)
    assert len(full) > 1
    few = landscape_symmetries(prob, 1)  # the symmetries found under a limit of one
    assert keys(class_members(prob, rep, limit=1, group=relabellings(prob))) == \
        keys([s for s in few if (s.reversal, tuple(int(u) for u in s.perm)) in keys(full)])
    assert len(few) < len(syms)
    assert keys(class_members(prob, rep, [rep])) == own


# --- stationary distributions above the GTH size, and every refusal of a distribution ----

@pytest.mark.parametrize("sparse", [False, True])
def test_the_lu_path_for_large_classes_gives_the_gth_distribution(monkeypatch, sparse):
    """Classes above ``GTH_MAX_N`` states take one LU solve; forced at small size, it
    agrees with GTH on every recurrent class of a reducible chain (and the transient
    states get zero)."""
    import meetingtime.chains as chains

    rng = np.random.default_rng(12)
    W = rng.random((7, 7)) + 0.1
    W[:4, 4:] = W[4:, :4] = 0.0
    W[4:6, 6] = 0.0
    W[6, 0] = 1.0  # closed classes {0, 1, 2, 3} and {4, 5}; 6 is transient
    P = W / W.sum(axis=1, keepdims=True)
    Pin = sp.csr_array(P) if sparse else P
    gth = mt.stationary_distributions(Pin).basis
    monkeypatch.setattr(chains, "GTH_MAX_N", 1)
    lu = mt.stationary_distributions(Pin).basis
    assert lu.shape == (2, 7) and np.all(lu[:, 6] == 0)
    np.testing.assert_allclose(lu, gth, rtol=1e-10, atol=1e-14)
    for pi in lu:
        np.testing.assert_allclose(pi @ P, pi, atol=1e-13)
        assert pi.sum() == pytest.approx(1.0)


@pytest.mark.parametrize("pi, error, text", [
    (np.full((3, 1), 1 / 3), mt.InvalidDistributionError, r"pi must be a vector, got shape"),
    (np.full(2, 0.5), mt.DimensionMismatchError, r"pi has 2 entries, the chain 3"),
    (np.array([0.5, np.nan, 0.5]), mt.InvalidDistributionError, "pi has a non-finite entry"),
    (np.array([0.6, -0.1, 0.5]), mt.InvalidDistributionError, r"pi\[1\] = -0.1 is negative"),
    (np.array([0.5, 0.25, 0.5]), mt.InvalidDistributionError, r"pi sums to 1.25, not 1"),
    (np.array([0.5, 0.25, 0.25]), mt.InvalidDistributionError, "not stationary"),
])
def test_every_refusal_of_a_distribution_says_what_is_wrong(pi, error, text):
    with pytest.raises(error, match=text):
        mt.check_distribution(pi, P3)


def test_a_distribution_at_the_edge_of_the_tolerance_is_accepted():
    pi = _stationary(P3)
    mt.check_distribution(pi + np.array([1e-9, -1e-9, 0.0]), P3)  # within 1e-8
    tiny = np.array([1.0 + 1e-9, -1e-9])  # a rounding-size negative entry is no error
    mt.check_distribution(tiny)
    with pytest.raises(mt.InvalidDistributionError, match="negative"):
        mt.check_distribution(np.array([1.0 + 2e-8, -2e-8]))


@pytest.mark.parametrize("sparse", [False, True])
def test_rows_off_by_more_than_rounding_are_rescaled_and_others_left_alone(sparse):
    """Within the tolerance, a row off by more than ``RESCALE_TOL`` is divided by its sum
    (so it sums to 1 to rounding); a row off by less is returned bit for bit; the input is
    never modified."""
    from meetingtime.chains import RESCALE_TOL

    P = P3.copy()
    P[0] *= 1 + 1e-10          # off by 1e-10: rescaled
    P[1] *= 1 + 0.4 * RESCALE_TOL  # off by rounding: left alone
    before = P.copy()
    Q = mt.validate_chain(sp.csr_array(P) if sparse else P)
    Q = Q.toarray() if sp.issparse(Q) else Q
    np.testing.assert_array_equal(P, before)
    assert abs(Q[0].sum() - 1) <= 4e-16
    np.testing.assert_allclose(Q[0], P3[0], rtol=1e-15)
    np.testing.assert_array_equal(Q[1], P[1])
    np.testing.assert_array_equal(Q[2], P[2])
    exact = mt.validate_chain(sp.csr_array(P3) if sparse else P3)
    exact = exact.toarray() if sp.issparse(exact) else exact
    np.testing.assert_array_equal(exact, P3)


def test_a_substochastic_iterate_is_left_as_it_is():
    """``stochastic=False`` (an optimizer's infeasible point): rows are not rescaled."""
    half = 0.5 * P3
    np.testing.assert_array_equal(mt.validate_chain(half, stochastic=False), half)


def _brute_force_symmetries(prob) -> list[tuple[bool, tuple[int, ...]]]:
    """Every involutive relabelling ``g`` of the graph fixing ``π_p``, ``π_e`` and mapping
    ``P_e`` (plain) or its time reversal (with reversal) to ``P_e``, by enumeration."""
    n = prob.n
    A, Q = prob.adjacency, prob.P_e
    R = mt.time_reversal(Q, prob.pi_e)
    out = []
    for g in itertools.permutations(range(n)):
        g = np.array(g)
        if not (np.array_equal(A[np.ix_(g, g)], A) and np.array_equal(g[g], np.arange(n))
                and np.allclose(prob.pi_p[g], prob.pi_p) and np.allclose(prob.pi_e[g], prob.pi_e)):
            continue
        for rev, target in ((False, Q), (True, R)):
            if not rev and np.array_equal(g, np.arange(n)):
                continue
            if np.abs(target[np.ix_(g, g)] - Q).max() <= 1e-12:
                out.append((rev, tuple(int(u) for u in g)))
    return sorted(out)


@pytest.mark.parametrize("graph, evader, pi_p", [("ring", "rw", "evader"),
                                                 ("grid", "rw", "evader"),
                                                 ("ring", "tour", "evader"),
                                                 ("ring", "rw", "mirror")])
def test_the_landscape_symmetries_are_every_involution_that_fixes_the_instance(graph, evader,
                                                                               pi_p):
    """Against enumeration of all ``n!`` relabellings: a ring and a grid (non-uniform ``π``)
    against the RW evader (reversible), a ring against a one-way lazy tour (not reversible:
    no reversal symmetry without a reflection), and a pursuer's ``π_p`` fixed by one
    reflection only (``mirror``)."""
    A = ring(6) if graph == "ring" else mt.graphs.grid(2, 3)
    Q = random_walk(A) if evader == "rw" else np.roll(np.eye(6), 1, axis=1) * 0.5 + np.eye(6) * 0.5
    pi = _stationary(Q)
    w = np.array([1.0, 2.0, 3.0, 4.0, 3.0, 2.0])  # fixed by u -> -u (mod 6) alone
    prob = mt.PursuerProblem(A, Q, pi, pi if pi_p == "evader" else w / w.sum())
    got = sorted((s.reversal, tuple(int(u) for u in s.perm)) for s in landscape_symmetries(prob))
    assert got == _brute_force_symmetries(prob) and got


def test_symmetry_classes_use_the_symmetries_group_and_limit_they_are_given():
    prob = _ring_problem(6)
    syms = landscape_symmetries(prob)
    full = symmetry_classes(prob)
    assert len(symmetry_classes(prob, syms, group=[np.arange(6)])) == len(syms) > len(full)
    assert len(symmetry_classes(prob, syms, limit=1)) == len(syms)
    assert len(symmetry_classes(prob, syms[:2])) <= 2
    assert len(symmetry_classes(prob, limit=1)) <= len(landscape_symmetries(prob, 1))


@pytest.mark.parametrize("kw, text", [({"limit": 0}, "limit must be a positive integer"),
                                      ({"limit": 2.5}, "limit must be a positive integer"),
                                      ({"tol": 0.0}, "tol must be a positive number"),
                                      ({"tol": np.nan}, "tol must be a positive number")])
def test_the_symmetry_search_refuses_bad_options(kw, text):
    with pytest.raises(mt.InvalidOptionError, match=text):
        landscape_symmetries(_ring_problem(6), **kw)


# --- the registry of linear-solve methods ---------------------------------------------------

def test_auto_chooses_by_size_finiteness_and_stochasticity():
    from meetingtime.linsolve import DENSE_MAX_N, SPARSE_MAX_N, choose_method

    assert (DENSE_MAX_N, SPARSE_MAX_N) == (20, 60)
    assert choose_method(20, True) == choose_method(20, False) == "dense"
    assert choose_method(21, True) == "krylov"
    assert choose_method(21, False) == "sparse" == choose_method(21, True, stochastic=False)
    assert choose_method(60, False) == "sparse" and choose_method(61, False) == "krylov"
    assert choose_method(61, True, stochastic=False) == "krylov"


def test_auto_takes_the_sparse_method_for_a_substochastic_iterate_of_middle_size():
    A = mt.graphs.grid(5, 5)
    P = random_walk(A)
    s = mt.meeting_system(0.9 * P, P, stochastic=False)
    assert s.method == "sparse"
    assert mt.meeting_system(P, P).method == "krylov"


def test_a_memory_budget_names_a_method_that_fits_or_says_none_does():
    from meetingtime.linsolve import factorize, get_method

    fin = mt.finite_pairs(P3, Q3)
    need = {m: get_method(m).memory_bytes(3, 9, 9) for m in ("dense", "sparse", "krylov")}
    small = min(need.values())
    with pytest.raises(mt.MemoryBudgetError, match="no method fits n = 3"):
        factorize(P3, Q3, fin, "dense", memory_limit=small - 1)
    fits = min(need, key=need.get)
    with pytest.raises(mt.MemoryBudgetError, match=f"use method='{fits}'"):
        factorize(P3, Q3, fin, max(need, key=need.get), memory_limit=small)
    assert factorize(P3, Q3, fin, fits, memory_limit=small).method == fits


def test_an_option_of_another_method_is_dropped_and_an_unknown_one_refused():
    from meetingtime.linsolve import available_methods, factorize

    assert available_methods() == ["auto", "dense", "sparse", "krylov"]
    fin = mt.finite_pairs(P3, Q3)
    s = factorize(P3, Q3, fin, "dense", rtol=1e-6)  # the iterative method's option
    assert s.method == "dense"
    with pytest.raises(mt.InvalidOptionError, match=r"unknown meeting-time option.*bogus"):
        factorize(P3, Q3, fin, "dense", bogus=1)
    with pytest.raises(mt.UnknownMethodError, match="available"):
        factorize(P3, Q3, fin, "nope")


def test_validating_a_sparse_chain_with_duplicate_entries_leaves_it_as_it_was():
    """Duplicates are summed on a copy (``sum_duplicates`` works in place)."""
    S = sp.csr_array((np.array([0.25, 0.25, 0.5, 1.0]), np.array([1, 1, 0, 0]),
                      np.array([0, 3, 4])), shape=(2, 2))
    before = (S.data.copy(), S.indices.copy(), S.indptr.copy())
    V = mt.validate_chain(S)
    np.testing.assert_array_equal(V.toarray(), [[0.5, 0.5], [1.0, 0.0]])
    for a, b in zip((S.data, S.indices, S.indptr), before, strict=True):
        np.testing.assert_array_equal(a, b)


@pytest.mark.parametrize("sparse", [False, True])
@pytest.mark.parametrize("P, text", [
    (np.ones((2, 3)) / 3, r"P must be a square 2-D matrix, got shape \(2, 3\)"),
    (np.array([[1 + 0j, 0], [0, 1]]), "P must have real numeric entries, got dtype complex"),
])
def test_what_is_not_a_real_square_matrix_is_refused(P, text, sparse):
    with pytest.raises(mt.InvalidChainError, match=text):
        mt.validate_chain(sp.csr_array(P) if sparse else P)


def test_the_row_sum_tolerance_follows_the_dtype():
    assert mt.chains.row_sum_tolerance(np.float64) == pytest.approx(1.4901161193847656e-08)
    assert mt.chains.row_sum_tolerance(np.float32) == pytest.approx(3.4526698300124393e-04)
    assert mt.chains.row_sum_tolerance(np.int64) == mt.chains.row_sum_tolerance(np.float64)
    assert mt.chains.row_sum_tolerance(bool) == mt.chains.row_sum_tolerance(np.float64)
    P32 = (P3 * (1 + 1e-5)).astype(np.float32)  # off by 1e-5: fine in float32 only
    mt.validate_chain(P32)
    mt.validate_chain(sp.csr_array(P32))
    with pytest.raises(mt.InvalidChainError, match="sums to"):
        mt.validate_chain(P32.astype(np.float64))


@pytest.mark.parametrize("sparse", [False, True])
def test_reversibility_and_the_time_reversal_dense_and_sparse(sparse):
    """Detailed balance holds for a random walk on an undirected graph (to ``tol``
    inclusive) and fails for a tour; ``P^*`` of a reversible chain is the chain, of a
    tour its transpose."""
    A = mt.graphs.grid(2, 3)
    R = random_walk(A)
    pi = _stationary(R)
    T = np.roll(np.eye(4), 1, axis=1) * 0.5 + np.eye(4) * 0.5
    wrap = sp.csr_array if sparse else np.asarray
    assert mt.is_reversible(wrap(R), pi)
    assert not mt.is_reversible(wrap(T), np.full(4, 0.25))
    F = pi[:, None] * R
    worst = float(np.abs(F - F.T).max())
    assert mt.is_reversible(wrap(T), np.full(4, 0.25), tol=0.125)  # |F - F^T| = 1/8
    assert not mt.is_reversible(wrap(T), np.full(4, 0.25), tol=0.124)
    assert worst <= 1e-15
    np.testing.assert_allclose(mt.time_reversal(wrap(R), pi), R, atol=1e-15)
    np.testing.assert_allclose(mt.time_reversal(wrap(T), [0.25] * 4), T.T, atol=1e-15)
    Ti = (np.roll(np.eye(4, dtype=int), 1, axis=1))
    np.testing.assert_allclose(mt.time_reversal(Ti, [1, 1, 1, 1]), Ti.T)


def test_the_sum_tolerance_of_a_distribution_grows_with_its_size():
    """``|sum - 1| <= tol * max(1, n)``: off by 2.5 tol is accepted for n = 3, not for n = 2."""
    tol = 1e-8
    three = np.array([0.5, 0.25, 0.25 + 2.5 * tol])
    mt.check_distribution(three, tol=tol)
    with pytest.raises(mt.InvalidDistributionError, match="sums to"):
        mt.check_distribution(np.array([0.5, 0.5 + 2.5 * tol]), tol=tol)
    mt.check_distribution(np.array([1.0 + 0.9 * tol]), tol=tol)
    with pytest.raises(mt.InvalidDistributionError, match="sums to"):
        mt.check_distribution(np.array([1.0 + 1.5 * tol]), tol=tol)
    ints = mt.check_distribution([1, 0, 0])
    assert ints.dtype == np.float64


@pytest.mark.parametrize("sparse", [False, True])
def test_every_refusal_of_a_chain_names_the_entry_or_row(sparse):
    wrap = sp.csr_array if sparse else np.asarray
    bad = P3.copy()
    bad[1, 2] = np.inf
    with pytest.raises(mt.InvalidChainError, match=r"P\[1, 2\] = inf is not finite"):
        mt.validate_chain(wrap(bad))
    bad = P3.copy()
    bad[2, 0], bad[2, 1] = -0.25, 0.85
    with pytest.raises(mt.InvalidChainError, match=r"P\[2, 0\] = -0.25 is negative"):
        mt.validate_chain(wrap(bad))
    bad = P3.copy()
    bad[2] *= 2
    with pytest.raises(mt.InvalidChainError, match=r"row 2 of P sums to 2.0"):
        mt.validate_chain(wrap(bad))
    ring4 = ring(4)
    off = np.array([[0.5, 0.0, 0.5, 0.0], [0.5, 0.5, 0.0, 0.0], [0.0, 0.5, 0.5, 0.0],
                    [0.5, 0.0, 0.0, 0.5]])  # 0 -> 2 is not an edge of the 4-ring
    with pytest.raises(mt.InvalidChainError, match=r"P\[0, 2\] = 0.5 but \(0, 2\) is not an"):
        mt.validate_chain(wrap(off), ring4)
    with pytest.raises(mt.DimensionMismatchError, match="P has 3 states but the graph has 4"):
        mt.validate_chain(wrap(P3), ring4)


def test_an_explicit_tolerance_is_used_for_the_rows_and_the_signs():
    near = P3.copy()
    near[0] *= 1 + 1e-6  # beyond the default 1.5e-8
    with pytest.raises(mt.InvalidChainError):
        mt.validate_chain(near)
    mt.validate_chain(near, tol=1e-5)
    mt.validate_chain(sp.csr_array(near), tol=1e-5)
    neg = P3.copy()
    neg[0, 0], neg[0, 1] = -1e-7, 0.3 + 0.5 + 1e-7
    with pytest.raises(mt.InvalidChainError, match="negative"):
        mt.validate_chain(neg)  # NEGATIVE_TOL is 1e-9
    mt.validate_chain(neg, tol=1e-6)


def test_a_graph_without_self_loops_refuses_a_chain_that_stays_put():
    """The adjacency given is taken as it is: no self-loop is added to it."""
    A = ring(4) & ~np.eye(4, dtype=bool)
    move = A / A.sum(axis=1, keepdims=True)
    stay = 0.5 * move + 0.5 * np.eye(4)
    with pytest.raises(mt.InvalidChainError, match=r"\(0, 0\) is not an edge"):
        mt.validate_chain(stay, A)
    mt.validate_chain(move, A)


def test_boolean_and_integer_chains_are_accepted_and_others_refused():
    perm = np.roll(np.eye(3, dtype=bool), 1, axis=1)  # a deterministic tour, as 0/1
    np.testing.assert_array_equal(mt.validate_chain(perm), perm.astype(float))
    np.testing.assert_array_equal(mt.validate_chain(perm.astype(int)), perm.astype(float))
    with pytest.raises(mt.InvalidChainError, match="real numeric entries, got dtype object"):
        mt.validate_chain(np.array([[1, None], [0, 1]], dtype=object))
    with pytest.raises(mt.InvalidChainError, match="real numeric entries, got dtype <U1"):
        mt.validate_chain(np.array([["a", "b"], ["c", "d"]]))
    with pytest.raises(mt.InvalidChainError, match="has no states"):
        mt.validate_chain(np.zeros((0, 0)))
    with pytest.raises(mt.InvalidChainError, match="not array-like"):
        mt.validate_chain([[1.0, 0.0], [1.0]])


# --- the meeting-time group: HVP with never-meeting pairs, GTH factors, timings ------------

def test_the_hvp_is_the_derivative_of_the_gradient_where_some_pairs_never_meet():
    """The evader may sit in an absorbing state the pursuer never reaches: those pairs never
    meet (``M = inf``) but carry no weight, so ``F`` and its derivatives are finite; the
    HVP is the central difference of the gradient along a direction that keeps ``π_p``
    stationary."""
    Q = np.array([[0.7, 0.3, 0.0], [0.4, 0.6, 0.0], [0.0, 0.0, 1.0]])
    pi = np.array([4 / 7, 3 / 7, 0.0])
    P = np.array([[0.55, 0.45, 0.0], [0.6, 0.4, 0.0], [1.0, 0.0, 0.0]])
    assert np.isinf(mt.meeting_times(P, Q)[:, 2]).all()
    D = 0.01 * np.array([[-3.0, 3.0, 0.0], [4.0, -4.0, 0.0], [0.0, 0.0, 0.0]])
    h = 1e-4
    gp = mt.mean_meeting_time_grad(P + h * D, Q, pi, pi)[1]
    gm = mt.mean_meeting_time_grad(P - h * D, Q, pi, pi)[1]
    H = mt.mean_meeting_time_hvp(P, Q, pi, pi, D)
    np.testing.assert_allclose(H, (gp - gm) / (2 * h), rtol=1e-6, atol=1e-9)
    assert np.abs(H).max() > 1e-3
    for Pp, Pe in ((sp.csr_array(P), Q), (P, sp.csr_array(Q))):
        np.testing.assert_allclose(mt.mean_meeting_time_hvp(Pp, Pe, pi, pi, D), H, rtol=1e-10,
                                   atol=1e-12)
    with pytest.raises(mt.DimensionMismatchError, match=r"direction D has shape \(2, 2\)"):
        mt.mean_meeting_time_hvp(P, Q, pi, pi, np.zeros((2, 2)))


def test_an_unknown_kemeny_convention_is_refused_by_name():
    with pytest.raises(mt.UnknownMethodError, match="unknown Kemeny convention 'modern'"):
        mt.kemeny_constant(P3, convention="modern")


@pytest.mark.parametrize("method", ["dense", "sparse", "krylov"])
def test_solve_seconds_never_exceed_the_time_that_passed(method):
    import time

    s = mt.meeting_system(P3, Q3, method)
    C = np.ones((3, 3))
    t0 = time.perf_counter()
    s.solve(C)
    s.solve_adjoint(C)
    s.solve_many(np.stack([C] * 6))
    assert 0 < s.stats.solve_seconds <= time.perf_counter() - t0


@pytest.mark.parametrize("case", ["one-pair", "sparse", "integer"])
def test_the_gth_factors_solve_what_lu_solves(monkeypatch, case):
    """Forced on (``GTH_RCOND = 2``): a pair with a single finite off-diagonal unknown (the
    pursuer lingers at 0, then walks into 1 and stays; the evader never moves: (0, 1) is
    its own successor), sparse chains, and an integer right-hand side; forward, adjoint and
    stacked solves against the LU factors."""
    from meetingtime.linsolve import dense

    if case == "one-pair":
        P, Q = np.array([[0.5, 0.5], [0.0, 1.0]]), np.eye(2)
    else:
        P, Q = P3, Q3
    fin = mt.finite_pairs(P, Q)
    if case == "one-pair":
        assert fin[0, 1] and not fin[1, 0]
    wrap = sp.csr_array if case == "sparse" else np.asarray
    lu = dense.DenseSystem(wrap(P), wrap(Q), fin)
    monkeypatch.setattr(dense, "GTH_RCOND", 2.0)
    gth = dense.DenseSystem(wrap(P), wrap(Q), fin)
    assert gth._gth is not None and lu._gth is None
    n = P.shape[0]
    C = np.where(fin, np.arange(1, n * n + 1).reshape(n, n), 0)
    if case != "integer":
        C = C.astype(float)
    np.testing.assert_allclose(gth.solve(C), lu.solve(C), rtol=1e-11, atol=1e-11)
    np.testing.assert_allclose(gth.solve_adjoint(C), lu.solve_adjoint(C), rtol=1e-11,
                               atol=1e-11)
    np.testing.assert_allclose(gth.solve_many(np.stack([C, 2 * C])),
                               lu.solve_many(np.stack([C, 2 * C])), rtol=1e-11, atol=1e-11)


# --- the pursuer problem's evaluator: strictness, caches, warm starts ----------------------

def test_an_infeasible_point_is_evaluated_only_when_allowed():
    prob = _ring_problem()
    x = prob.from_matrix(0.5 * _tour() + 0.5 * random_walk(ring(5)))
    half = 0.5 * x
    with pytest.raises(mt.InvalidChainError, match="sums to"):
        prob.objective(half)
    with prob.allowing_infeasible() as p:
        assert p is prob and not prob.strict
        F = prob.objective(half)
    assert prob.strict
    P = prob.to_matrix(half)
    expect = mt.solve_meeting_times(P, prob.P_e, stochastic=False).M
    assert F == pytest.approx(float(np.sum(np.outer(prob.pi_p, prob.pi_e) * expect)))
    with pytest.raises(RuntimeError), prob.allowing_infeasible():
        raise RuntimeError("inside")
    assert prob.strict  # restored on the way out of an exception too


@pytest.mark.parametrize("bad, text", [(np.nan, "NaN or infinite"), (-0.1, "negative")])
def test_a_point_with_a_nan_or_a_negative_entry_is_refused(bad, text):
    prob = _ring_problem()
    x = prob.from_matrix(_tour())
    x[0] = bad
    with pytest.raises(mt.MeetingTimeError, match=text):
        prob.objective(x)


def test_a_negative_entry_within_rounding_is_evaluated_as_zero():
    prob = _ring_problem()
    x = prob.from_matrix(_tour())
    y = x.copy()
    y[x == 0] = -1e-13
    with prob.allowing_infeasible():
        assert prob.objective(y) == pytest.approx(prob.objective(x), rel=1e-9)


def test_the_finiteness_cache_follows_every_support():
    """``_finite`` reuses a support's mask and a known all-finite support's supersets;
    along a sequence of supports (repeated, shrunk, grown) it is ``finite_pairs``."""
    prob = mt.PursuerProblem(ring(4), np.eye(4), np.full(4, 0.25), np.full(4, 0.25))
    T = np.roll(np.eye(4), 1, axis=1)
    seq = [np.eye(4), 0.5 * (np.eye(4) + T), np.eye(4), T, 0.5 * (np.eye(4) + T),
           0.25 * np.eye(4) + 0.75 * T]
    for P in seq:
        np.testing.assert_array_equal(prob._finite(P), mt.finite_pairs(P, prob.P_e))


def test_warm_starts_change_an_evaluation_only_within_its_tolerance():
    prob = _grid_problem("krylov")
    x, y = prob.random_feasible(1), prob.random_feasible(2)
    cold = prob.value_and_gradient(y)
    prob.reset_warm_starts()
    prob.value_and_gradient(x)
    warm = prob.value_and_gradient(y)  # warm-started from x's solves
    assert warm[0] == pytest.approx(cold[0], rel=1e-9)
    np.testing.assert_allclose(warm[1], cold[1], rtol=1e-7, atol=1e-9)
    prob.reset_warm_starts()
    assert prob._cache is None and prob._lam0 is None and prob._cap_pre is None


def test_a_hessian_over_its_time_limit_is_refused_before_the_rest_of_its_solves():
    """Without the structured path the m solves are timed from the first few: a limit the
    estimate exceeds raises SolverError before the rest; a generous one changes nothing."""
    prob = _grid_problem("krylov")
    x = prob.random_feasible(3)
    H = prob.hessian(x, structured=False)
    with pytest.raises(mt.SolverError, match="the exact Hessian needs about"):
        prob.hessian(x, structured=False, time_limit=1e-12)
    np.testing.assert_allclose(prob.hessian(x, structured=False, time_limit=1e6), H,
                               rtol=1e-9, atol=1e-12 * np.abs(H).max())


def test_a_chain_comes_back_as_float64_whatever_its_dtype():
    perm = np.roll(np.eye(3, dtype=np.int64), 1, axis=1)
    for P in (perm, sp.csr_array(perm), perm.astype(np.float32),
              sp.csr_array(perm.astype(np.float32))):
        V = mt.validate_chain(P)
        assert V.dtype == np.float64
        np.testing.assert_array_equal(V.toarray() if sp.issparse(V) else V, perm)


@pytest.mark.parametrize("method", ["dense", "sparse", "krylov"])
def test_set_up_and_solve_seconds_add_up_on_a_clock_that_ticks_once_per_reading(method,
                                                                               monkeypatch):
    """With ``time.perf_counter`` replaced by a counter, every timed section adds exactly
    the readings between its start and end: the totals are sums, never the last term."""
    import time

    ticks = iter(range(10**6))
    monkeypatch.setattr(time, "perf_counter", lambda: float(next(ticks)))
    s = mt.meeting_system(P3, Q3, method)
    setup = s.stats.setup_seconds
    assert setup >= 1
    C = np.ones((3, 3))
    before = s.stats.solve_seconds
    s.solve(C)
    one = s.stats.solve_seconds - before
    assert one >= 1
    s.solve(C)
    assert s.stats.solve_seconds - before == pytest.approx(2 * one)
    s.solve_adjoint(C)
    s.solve_adjoint(C)
    adj = s.stats.solve_seconds - before - 2 * one
    assert adj >= 2 and adj % 2 == 0
    s.solve_many(np.stack([C] * 6))
    assert s.stats.solve_seconds > before + 2 * one + adj
    assert s.stats.setup_seconds == setup


@pytest.mark.parametrize("method", ["dense", "sparse", "krylov"])
def test_chains_that_never_move_meet_only_where_they_start_together(method):
    """``P_p = P_e = I``: no off-diagonal pair ever meets (the system has no off-diagonal
    unknowns at all) and a diagonal pair meets at t = 1."""
    M = mt.meeting_times(np.eye(3), np.eye(3), method=method)
    np.testing.assert_allclose(np.diag(M), [1.0, 1.0, 1.0], rtol=1e-14)
    assert np.isinf(M[~np.eye(3, dtype=bool)]).all()


@pytest.mark.parametrize("method", ["dense", "sparse", "krylov"])
@pytest.mark.parametrize("pair", sorted(SYSTEM_PAIRS))
def test_the_operator_and_its_adjoint_are_adjoint_on_every_matrix(method, pair):
    """``<L_U(X), Λ> = <X, L_U*(Λ)>`` for any ``X`` and ``Λ`` — entries on pairs that never
    meet included, where both operators must ignore their input."""
    P, Q = SYSTEM_PAIRS[pair]
    s = mt.meeting_system(P, Q, method)
    rng = np.random.default_rng(4)
    X, L = rng.standard_normal((3, 3)), rng.standard_normal((3, 3))
    assert np.sum(s.apply(X) * L) == pytest.approx(np.sum(X * s.apply_adjoint(L)), rel=1e-12)


@pytest.mark.parametrize("which", ["pi_p", "pi_e"])
def test_the_mean_meeting_time_names_the_distribution_it_refuses(which):
    kw = {which: np.array([0.5, 0.25, 0.25])}
    with pytest.raises(mt.InvalidDistributionError, match=rf"\b{which}\b"):
        mt.mean_meeting_time(P3, Q3, **kw)


def test_the_mean_meeting_time_passes_its_method_and_options_on():
    with pytest.raises(mt.UnknownMethodError):
        mt.mean_meeting_time(P3, Q3, method="no-such-method")
    with pytest.raises(mt.InvalidOptionError):
        mt.mean_meeting_time(P3, Q3, method="dense", no_such_option=1)
    with pytest.raises(mt.UnknownMethodError, match="unknown hitting-time method 'nope'"):
        mt.hitting_times(P3, method="nope")


def test_the_relabellings_are_the_automorphisms_that_fix_the_evader():
    """On the 6-ring: a one-way lazy tour is fixed by the 6 rotations only, the RW by all
    12 symmetries of the hexagon (identity included in both)."""
    from meetingtime.symmetry import relabellings

    A = ring(6)
    tour = np.roll(np.eye(6), 1, axis=1) * 0.5 + np.eye(6) * 0.5
    for Q, count in ((tour, 6), (random_walk(A), 12)):
        pi = _stationary(Q)
        group = relabellings(mt.PursuerProblem(A, Q, pi, pi))
        assert len(group) == count
        assert any(np.array_equal(g, np.arange(6)) for g in group)
        for g in group:
            np.testing.assert_allclose(Q[np.ix_(g, g)], Q, atol=1e-12)


def test_a_memory_budget_error_reports_the_estimate_and_the_limit_in_gib():
    """Checked before any allocation: a 200-node pair would need the dense method's estimate
    (tens of GiB); the message gives it and the limit in GiB and names a method that fits."""
    from meetingtime.linsolve import factorize, get_method

    P = random_walk(ring(200))
    fin = np.ones((200, 200), dtype=bool)
    nnz = int(np.count_nonzero(P))
    need = get_method("dense").memory_bytes(200, nnz, nnz) / 2**30
    with pytest.raises(mt.MemoryBudgetError) as err:
        factorize(P, P, fin, "dense", memory_limit=2**30)
    assert str(err.value) == (f"method 'dense' needs about {need:.1f} GiB for n = 200 (limit "
                              f"1.0 GiB); use method='krylov'")
    small = min(get_method(m).memory_bytes(200, nnz, nnz) for m in ("sparse", "krylov")) - 1
    with pytest.raises(mt.MemoryBudgetError) as err:
        factorize(P, P, fin, "dense", memory_limit=small)
    assert str(err.value) == f"no method fits n = 200 in {small / 2**30:.3g} GiB"


def test_every_verification_is_a_complete_record():
    """Feasible or not, a verification carries a bool, the objective (NaN when it has
    none), the residuals measured, the tolerance it was judged by and why it failed."""
    prob = _ring_problem()
    cases = [(_tour(), True), (np.eye(4), False), (np.zeros((5, 5)), False),
             (0.5 * _tour(), False)]
    for P, ok in cases:
        v = prob.verify(P, tol=1e-7)
        assert v.feasible is ok and v.tol == 1e-7
        assert isinstance(v.residuals, dict) and isinstance(v.message, str)
        assert (v.message == "") is ok
        if P.shape == (5, 5) and P.any():
            assert set(v.residuals) == {"row_sum", "stationarity", "negativity", "off_graph"}
            assert np.isfinite(v.objective)


def test_verify_recomputes_a_chain_whose_cleaning_breaks_stationarity():
    """A chain with mass off the graph is cleaned (off-graph mass dropped, rows
    renormalised) before its objective is recomputed; when ``pi_p`` is then no longer
    stationary, the objective is ``pi_p^T M pi_e`` of the cleaned chain's meeting times."""
    prob = _ring_problem()
    P = _tour()
    P[0] = [0.0, 0.5, 0.25, 0.0, 0.25]  # 0 -> 2 is not an edge of the 5-ring
    v = prob.verify(P)
    assert not v.feasible and v.residuals["off_graph"] == pytest.approx(0.25)
    Pc = np.where(prob.adjacency, P, 0.0)
    Pc /= Pc.sum(axis=1, keepdims=True)
    with pytest.raises(mt.InvalidDistributionError):  # pi_p is not stationary for it
        mt.check_distribution(prob.pi_p, Pc)
    M = mt.meeting_times(Pc, prob.P_e)
    assert v.objective == pytest.approx(float(prob.pi_p @ M @ prob.pi_e), rel=1e-10)


def test_a_complete_graph_has_no_off_graph_residual():
    A = mt.graphs.complete(4)
    Q = random_walk(A)
    pi = _stationary(Q)
    prob = mt.PursuerProblem(A, Q, pi, pi)
    v = prob.verify(Q)
    assert v.residuals["off_graph"] == 0.0 and v.feasible
    assert prob.verify(Q, method="dense").objective == pytest.approx(v.objective, rel=1e-12)


@pytest.mark.parametrize("dense_max", [200_000, 0])
def test_least_squares_multipliers_minimise_the_reduced_gradient_on_the_free_set(dense_max):
    """``λ = argmin ||(g - A^T λ)_F||`` over the free variables ``F = {x > 1e-9}``: its
    residual is numpy's least-squares optimum, on the dense and the sparse path."""
    prob = _grid_problem()
    x = prob.random_feasible(7)
    x[::5] = 0.0
    g = prob.gradient(prob.random_feasible(8))
    At = prob._constraint_matrices()[2]
    free = x > 1e-9
    assert free.sum() > At.shape[1]
    AF = At.toarray()[free]
    best = np.linalg.norm(g[free] - AF @ np.linalg.lstsq(AF, g[free], rcond=None)[0])
    lam = prob._least_squares_multipliers(At, g, x, dense_max=dense_max)
    assert np.linalg.norm((g - At @ lam)[free]) == pytest.approx(best, rel=1e-8, abs=1e-12)


def _natural_residual(prob, x, g, lam):
    """The natural KKT residual of the docstring, ``max(max_i |min(x_i, r_i / s)|,
    feasibility)`` with ``r = g - A^T λ s`` and ``s = max(1, ||g||_∞)``, written out."""
    A, _ = prob.constraints()
    s = max(1.0, float(np.abs(g).max()))
    nat = float(np.abs(np.minimum(x, g / s - A.T @ lam)).max())
    return max(nat, max(prob.feasibility(x).values()))


def _lstsq_multipliers(prob, x, g, free_tol):
    A, _ = prob.constraints()
    s = max(1.0, float(np.abs(g).max()))
    free = x > free_tol
    return np.linalg.lstsq(A.toarray().T[free], (g / s)[free], rcond=None)[0]


def _near_tour(eps: float = 1e-7):
    """A feasible point near the optimal tour of the 5-ring: its off-tour entries
    (``eps / 3``) lie between the two free-set thresholds ``1e-9`` and ``1e-6``."""
    prob = _ring_problem()
    return prob, prob.from_matrix((1 - eps) * _tour() + eps * random_walk(ring(5)))


def test_the_cheap_kkt_residual_is_the_least_squares_one_of_the_first_free_set():
    """``solve_lp=False`` without multipliers: the natural residual of the least-squares
    multipliers of ``{x > free_tols[0]}``; given multipliers (scaled like the gradient) are
    used as they are; a gradient below 1 in size is not scaled."""
    prob, x = _near_tour()
    g = prob.gradient(x)
    cheap = {}
    for tols in ((1e-9, 1e-6), (1e-6, 1e-9)):
        lam = _lstsq_multipliers(prob, x, g, tols[0])
        cheap[tols] = prob.kkt_residual(x, solve_lp=False, free_tols=tols)
        assert cheap[tols] == pytest.approx(_natural_residual(prob, x, g, lam), rel=1e-9,
                                            abs=1e-15)
    assert cheap[(1e-9, 1e-6)] != pytest.approx(cheap[(1e-6, 1e-9)], rel=1e-3)
    lam = np.linspace(-1.0, 1.0, 2 * prob.n - 1)
    s = max(1.0, float(np.abs(g).max()))
    assert prob.kkt_residual(x, g, multipliers=[lam * s], solve_lp=False) == pytest.approx(
        _natural_residual(prob, x, g, lam), rel=1e-12)
    small = 0.5 * g / np.abs(g).max()  # ||g||_inf = 1/2: s = 1
    lam = _lstsq_multipliers(prob, x, small, 1e-9)
    assert prob.kkt_residual(x, small, solve_lp=False) == pytest.approx(
        _natural_residual(prob, x, small, lam), rel=1e-9, abs=1e-15)


def test_the_kkt_residual_accepts_a_cheap_certificate_without_its_lps(monkeypatch):
    """``accept_below`` at or above the cheap (least-squares) residual returns it and
    solves no LP; below it, the LPs are solved."""
    prob = _ring_problem()
    x = prob.random_feasible(3)
    cheap = prob.kkt_residual(x, solve_lp=False)
    exact = prob.kkt_residual(x)
    assert exact < cheap

    def no_lp(*args, **kwargs):
        raise AssertionError("an LP was solved")

    with monkeypatch.context() as m:
        m.setattr(mt.PursuerProblem, "_violation_minimising_multipliers", no_lp)
        assert prob.kkt_residual(x, accept_below=cheap) == cheap
        assert prob.kkt_residual(x, accept_below=2 * cheap) == cheap
        with pytest.raises(AssertionError, match="an LP"):
            prob.kkt_residual(x, accept_below=0.999 * cheap)
    assert prob.kkt_residual(x, accept_below=0.999 * cheap) == pytest.approx(exact)
    prob, x = _near_tour()  # the cheap candidate's free set is that of free_tols[0]
    tols = (1e-6, 1e-9)
    cheap = prob.kkt_residual(x, solve_lp=False, free_tols=tols)
    with monkeypatch.context() as m:
        m.setattr(mt.PursuerProblem, "_violation_minimising_multipliers", no_lp)
        assert prob.kkt_residual(x, free_tols=tols, accept_below=cheap) == cheap


def test_each_free_set_threshold_reaches_its_lp():
    """``free_tols`` are the LPs' free-set thresholds: one threshold alone gives that LP's
    residual, and the default pair gives the better of the two."""
    prob, x = _near_tour()
    r9 = prob.kkt_residual(x, free_tols=(1e-9,))
    r6 = prob.kkt_residual(x, free_tols=(1e-6,))
    assert r9 != pytest.approx(r6, rel=1e-3)
    assert prob.kkt_residual(x) == pytest.approx(min(r9, r6), rel=1e-12)


def test_verify_judges_a_residual_equal_to_its_tolerance_feasible_and_names_only_those_above():
    prob = _ring_problem()
    P = _tour() * (1 + 1e-6)  # row sums 1 + 1e-6; stationarity off by 2e-7
    res = prob.verify(P).residuals
    assert res["row_sum"] > res["stationarity"] > 0
    assert prob.verify(P, tol=res["row_sum"]).feasible
    v = prob.verify(P, tol=res["stationarity"])
    assert not v.feasible and "row_sum" in v.message and "stationarity" not in v.message


def _ring_parts(n: int = 5):
    A = ring(n)
    Q = random_walk(A)
    return A, Q, _stationary(Q)


@pytest.mark.parametrize("field, bad, error, text", [
    ("P_e", lambda A, Q, pi: np.full(Q.shape, 1 / Q.shape[0]), mt.InvalidChainError, "P_e"),
    ("P_e", lambda A, Q, pi: random_walk(ring(4)), mt.DimensionMismatchError,
     "P_e has 4 states but the graph has 5"),
    ("pi_e", lambda A, Q, pi: np.array([0.3, 0.1, 0.2, 0.2, 0.2]), mt.InvalidDistributionError,
     "pi_e is not stationary"),
    ("pi_e", lambda A, Q, pi: np.full(5, 0.3), mt.InvalidDistributionError, "pi_e sums"),
    ("pi_p", lambda A, Q, pi: np.full(5, 0.3), mt.InvalidDistributionError, "pi_p sums"),
    ("pi_p", lambda A, Q, pi: np.full(4, 0.25), mt.DimensionMismatchError,
     "pi_p and the graph"),
    ("eval_kernel", lambda A, Q, pi: 1, mt.InvalidOptionError, "eval_kernel must be True"),
])
def test_the_problem_refuses_each_bad_part_by_name(field, bad, error, text):
    """An evader chain off the graph or of another size, a distribution that is not one
    (or not stationary for the evader), a non-bool ``eval_kernel``: each refused, named."""
    A, Q, pi = _ring_parts()
    kw = {"adjacency": A, "P_e": Q, "pi_e": pi, "pi_p": pi}
    kw[field] = bad(A, Q, pi)
    with pytest.raises(error, match=text):
        mt.PursuerProblem(**kw)


def test_a_sparse_evader_chain_is_kept_dense_and_gives_the_same_problem():
    A, Q, pi = _ring_parts()
    dense, sparse = (mt.PursuerProblem(A, E, pi, pi) for E in (Q, sp.csr_array(Q)))
    assert isinstance(sparse.P_e, np.ndarray) and sparse.P_e.dtype == np.float64
    x = dense.random_feasible(0)
    assert sparse.objective(x) == dense.objective(x)


def test_from_matrix_takes_any_array_like_and_refuses_off_graph_mass_above_rounding():
    prob = _ring_problem()
    T = _tour()
    x = prob.from_matrix(T)
    for P in (sp.csr_array(T), T.astype(np.int64), T.tolist()):
        y = prob.from_matrix(P)
        assert y.dtype == np.float64 and np.array_equal(y, x)
    assert prob.from_matrix(T * 0.5).dtype == np.float64
    off = T.copy()
    off[0, 2] = 1e-12  # 0 -> 2 is not an edge: rounding-level mass is dropped
    assert np.array_equal(prob.from_matrix(off), x)
    off[0, 2] = 2e-12
    with pytest.raises(mt.InvalidChainError, match="not an edge"):
        prob.from_matrix(off)
    with pytest.raises(mt.DimensionMismatchError, match=r"shape \(4, 4\), expected \(5, 5\)"):
        prob.from_matrix(np.eye(4))


def test_balance_flows_falls_back_to_sinkhorn_where_newton_finds_no_balancing():
    """``[[0, 1], [1, 1]]`` cannot be balanced to marginals ``(0.7, 0.3)`` (row 0 puts 0.7
    on the column that may hold 0.3): Newton gives up, and the answer is Sinkhorn's last
    finite pair within the given iteration budget."""
    W = np.array([[0.0, 1.0], [1.0, 1.0]])
    pi = np.array([0.7, 0.3])
    assert _balance_newton(W, pi, 1e-15) is None
    runs = [balance_flows(W, pi, max_iter=k) for k in (50, 400)]
    for F, k in zip(runs, (50, 400), strict=True):
        np.testing.assert_array_equal(F, _balance_sinkhorn(W, pi, 1e-15, k))
    assert not np.array_equal(*runs)


def test_an_infeasible_iterate_whose_fast_path_fails_is_evaluated_by_direct_lu(monkeypatch):
    """Non-strict, up to n = 150: a SolverError of the fast path (an iterate whose rows do
    not sum to 1) is answered by the sparse direct solve, value and gradient; strict, it is
    raised."""
    import meetingtime.problem as problem

    prob = _ring_problem()
    x = 0.9 * prob.random_feasible(0)
    with prob.allowing_infeasible():
        want = prob.value_and_gradient(x)
    real = problem.solve_meeting_times
    methods = []

    def fast_path_fails(P, Q, method, **kw):
        methods.append(method)
        if method != "sparse":
            raise mt.SolverError("the fast path stalled")
        return real(P, Q, method, **kw)

    monkeypatch.setattr(problem, "solve_meeting_times", fast_path_fails)
    prob.reset_warm_starts()
    with prob.allowing_infeasible():
        value, grad = prob.value_and_gradient(x)
    assert methods == ["auto", "sparse"]
    assert value == pytest.approx(want[0], rel=1e-12)
    np.testing.assert_allclose(grad, want[1], rtol=1e-10)
    prob.reset_warm_starts()
    with prob.allowing_infeasible():
        assert prob.objective(x) == pytest.approx(want[0], rel=1e-12)
    prob.reset_warm_starts()
    with pytest.raises(mt.SolverError, match="stalled"):
        prob.objective(prob.random_feasible(1))


def test_the_hessian_at_an_infeasible_iterate_of_a_krylov_problem_is_the_dense_one():
    """No structured path at an infeasible iterate: the Krylov problem's Hessian is solved
    on one sparse LU instead, and equals the dense problem's."""
    dense, krylov = _grid_problem("dense"), _grid_problem("krylov")
    x = 0.9 * dense.random_feasible(2)
    with dense.allowing_infeasible(), krylov.allowing_infeasible():
        H = dense.hessian(x)
        np.testing.assert_allclose(krylov.hessian(x), H, rtol=1e-8,
                                   atol=1e-10 * np.abs(H).max())


def test_the_finiteness_of_a_problem_is_searched_once_per_support(monkeypatch):
    """``finite_pairs`` runs once per new support, not for a repeated one nor for a
    superset of a support known to meet surely; the evader's structure is computed once."""
    import meetingtime.finiteness as finiteness
    import meetingtime.problem as problem

    prob = mt.PursuerProblem(ring(4), np.eye(4), np.full(4, 0.25), np.full(4, 0.25))
    searches, structures = [], []
    real_search, real_structure = problem.finite_pairs, problem.chain_structure

    def search(P, Q, **kw):
        searches.append(P > 0)
        return real_search(P, Q, **kw)

    def structure(P):
        structures.append(P is prob.P_e)
        return real_structure(P)

    T = np.roll(np.eye(4), 1, axis=1)
    half = 0.5 * (np.eye(4) + T)
    seq = (T, T, 0.3 * np.eye(4) + 0.7 * T, half, half + 0.0)
    want = [real_search(P, prob.P_e) for P in seq]
    monkeypatch.setattr(problem, "finite_pairs", search)
    monkeypatch.setattr(problem, "chain_structure", structure)
    monkeypatch.setattr(finiteness, "chain_structure", structure)
    for P, finite in zip(seq, want, strict=True):
        np.testing.assert_array_equal(prob._finite(P), finite)
    assert len(searches) == 1  # T is all-finite; the others are T's supersets
    prob._finite(np.eye(4))  # a new support, not a superset: searched
    prob._finite(np.eye(4))
    assert len(searches) == 2 and sum(structures) == 1


def test_the_hessians_time_estimate_is_the_time_of_its_first_solves_scaled_to_all(
        monkeypatch):
    """On a clock that advances one second per column solved, the estimate after the
    first solves is exactly ``m`` seconds: a limit below it is refused, one at it or
    above is not."""
    from types import SimpleNamespace

    import meetingtime.problem as problem
    from meetingtime.linsolve.sparse import SparseSystem

    clock = [0.0]
    real = SparseSystem.solve_many

    def timed(self, Cs):
        clock[0] += len(Cs)
        return real(self, Cs)

    monkeypatch.setattr(SparseSystem, "solve_many", timed)
    monkeypatch.setattr(problem, "time", SimpleNamespace(perf_counter=lambda: clock[0]))
    prob = _grid_problem("sparse")
    x = prob.random_feasible(3)
    H = prob.hessian(x, structured=False)
    m = prob.m
    with pytest.raises(mt.SolverError, match=f"needs about {m} s"):
        prob.hessian(x, structured=False, time_limit=m - 0.5)
    for limit in (m, m + 0.5):
        np.testing.assert_allclose(prob.hessian(x, structured=False, time_limit=limit), H,
                                   rtol=1e-12, atol=1e-14 * np.abs(H).max())


def test_an_entry_at_minus_rounding_is_evaluated_as_zero():
    """``x >= -1e-12`` is a nonnegative point up to rounding, evaluated with those entries
    at 0; below, it is refused."""
    prob = _ring_problem()
    P = 0.5 * _tour() + 0.5 * np.eye(5)
    x = prob.from_matrix(P)
    k = int(np.flatnonzero(prob.rows == prob.cols)[0])  # a self-loop
    j = int(np.flatnonzero((prob.rows == 0) & (prob.cols == 4))[0])  # 0 -> 4, unused
    y = x.copy()
    y[j] = -1e-12
    y[k] += 1e-12  # row 0 still sums to 1
    z = x.copy()
    z[k] += 1e-12
    with prob.allowing_infeasible():
        assert prob.objective(y) == prob.objective(z)
        y[j] = -2e-12
        with pytest.raises(mt.MeetingTimeError, match="negative"):
            prob.objective(y)


@pytest.mark.parametrize("n, falls_back", [(150, True), (151, False)])
def test_the_direct_fallback_of_an_infeasible_iterate_stops_at_n_150(monkeypatch, n,
                                                                     falls_back):
    import meetingtime.problem as problem

    prob = _ring_problem(n)
    x = 0.9 * prob.from_matrix(random_walk(ring(n)))
    real = problem.solve_meeting_times

    def fast_path_fails(P, Q, method, **kw):
        if method != "sparse":
            raise mt.SolverError("the fast path stalled")
        return real(P, Q, method, **kw)

    monkeypatch.setattr(problem, "solve_meeting_times", fast_path_fails)
    with prob.allowing_infeasible():
        if falls_back:
            assert np.isfinite(prob.objective(x))
        else:
            with pytest.raises(mt.SolverError, match="stalled"):
                prob.objective(x)


@pytest.mark.parametrize("spread", [6, 10, 16])
def test_newton_balances_weights_that_span_many_decades_by_damped_steps(spread):
    """Weights ``U(0,1)^spread`` on the 3 x 3 grid (down to ``1e-16`` and below) and a
    skewed ``π``: full Newton steps overshoot, the line search damps them, and Newton
    itself reaches the marginals to rounding (no Sinkhorn fallback)."""
    rng = np.random.default_rng(0)
    A = mt.graphs.grid(3, 3)
    W = np.where(A, rng.random((9, 9)) ** spread, 0.0)
    pi = rng.random(9) ** 2
    pi /= pi.sum()
    F = _balance_newton(W, pi, 1e-15)
    assert F is not None
    for axis in (0, 1):
        assert np.abs(F.sum(axis) / pi - 1).max() <= 1e-13
    assert ((F > 0) == (W > 0)).all()
    np.testing.assert_allclose(balance_flows(W, pi), F, rtol=1e-12, atol=0)


def test_newton_out_of_steps_returns_its_best_iterate_only_at_rounding_level():
    """With too few steps for ``tol``, Newton returns its best iterate if that is at the
    rounding floor (relative row error <= 1e-12), else ``None`` (Sinkhorn's turn)."""
    from meetingtime.problem import ROUNDING_FLOOR

    rng = np.random.default_rng(0)
    W = np.where(mt.graphs.grid(3, 3), rng.random((9, 9)) ** 6, 0.0)
    pi = rng.random(9) ** 2
    pi /= pi.sum()
    outcomes = []
    for steps in range(1, 16):
        F = _balance_newton(W, pi, 0.0, max_steps=steps)
        outcomes.append(F is not None)
        if F is not None:
            assert np.abs(F.sum(1) / pi - 1).max() <= ROUNDING_FLOOR
            np.testing.assert_allclose(F.sum(0), pi, rtol=1e-14)
    assert not outcomes[0] and any(outcomes)


@pytest.mark.parametrize("method", ["dense", "sparse", "krylov"])
def test_the_masked_operator_and_its_adjoint_are_adjoint(method):
    """``<Λ, L_U(X)> = <L_U*(Λ), X>`` for every ``X``, ``Λ``, with pairs that never meet
    masked out of both operators (``U``: the finite pairs)."""
    from meetingtime.linsolve import factorize

    rng = np.random.default_rng(7)
    P, Q = (W / W.sum(1, keepdims=True) for W in rng.random((2, 4, 4)))
    finite = np.ones((4, 4), dtype=bool)
    finite[0, 2] = finite[3, 1] = finite[1, 0] = False
    system = factorize(P, Q, finite, method)
    for _ in range(3):
        X, L = rng.standard_normal((2, 4, 4))
        assert np.sum(L * system.apply(X)) == pytest.approx(
            np.sum(system.apply_adjoint(L) * X), rel=1e-12)


@pytest.mark.parametrize("method", ["dense", "sparse"])
def test_a_systems_setup_time_is_within_the_time_of_its_construction(method):
    import time

    from meetingtime.linsolve import factorize

    P = random_walk(ring(30))
    t = time.perf_counter()
    system = factorize(P, P, np.ones((30, 30), dtype=bool), method)
    elapsed = time.perf_counter() - t
    assert 0.0 < system.stats.setup_seconds <= elapsed


def test_dense_and_sparse_agree_where_the_finite_pairs_are_not_symmetric():
    """Pairs that never meet need not be symmetric in (pursuer, evader): chains with
    absorbing states and one-way edges; the dense (GTH, column-major unknowns) and sparse
    methods give the same meeting times, ``inf`` included."""
    rng = np.random.default_rng(11)
    seen = 0
    for _ in range(20):
        P, Q = (np.where(rng.random((5, 5)) < 0.35, rng.random((5, 5)), 0.0) + np.eye(5)
                * (rng.random(5) < 0.5)[:, None] for _ in range(2))
        P[P.sum(1) == 0, 0] = 1.0
        Q[Q.sum(1) == 0, 4] = 1.0
        P, Q = P / P.sum(1, keepdims=True), Q / Q.sum(1, keepdims=True)
        finite = mt.finite_pairs(P, Q)
        if (finite == finite.T).all() or finite.all():
            continue
        seen += 1
        dense, sparse = mt.meeting_times(P, Q, method="dense"), mt.meeting_times(P, Q,
                                                                               method="sparse")
        np.testing.assert_array_equal(np.isinf(dense), ~finite)
        np.testing.assert_allclose(dense, sparse, rtol=1e-10)
    assert seen >= 5


@pytest.mark.parametrize("P", [[["a"] * 5] * 5, [[0.5, 0.5], [1.0]], object()])
def test_verify_answers_what_is_not_a_matrix_as_infeasible_with_the_reason(P):
    v = _ring_problem().verify(P, tol=1e-7)
    assert v.feasible is False and np.isnan(v.objective) and v.residuals == {}
    assert v.tol == 1e-7 and v.message.startswith("not a matrix: ")


def test_a_verification_whose_solve_fails_says_why_and_a_misspelt_method_is_refused(
        monkeypatch):
    """A failed solve of a valid chain (a stalled Krylov solve, a memory budget) is an
    infeasible verification that says why, with the residuals measured; a method name
    that does not exist is the caller's error, raised."""
    import meetingtime.problem as problem

    prob = _ring_problem()
    with pytest.raises(mt.UnknownMethodError):
        prob.verify(_tour(), method="nope")

    def stalled(*args, **kwargs):
        raise mt.SolverError("GMRES stalled")

    monkeypatch.setattr(problem, "solve_meeting_times", stalled)
    v = prob.verify(_tour(), tol=1e-7)
    assert v.feasible is False and np.isnan(v.objective) and v.tol == 1e-7
    assert v.residuals == {"row_sum": 0.0, "stationarity": 0.0, "negativity": 0.0,
                           "off_graph": 0.0}
    assert v.message == "GMRES stalled"


def test_pairs_of_zero_weight_that_never_meet_leave_the_objective_finite():
    """``F = sum w_ij M_ij`` counts only pairs of positive weight: a pursuer that can stand
    for ever on a state of zero stationary weight (never visited by the evader's recurrent
    class) has pairs that never meet, of weight zero, and a finite ``F``."""
    A = mt.graphs.complete(4)
    Q = np.array([[0.5, 0.5, 0, 0], [0.5, 0.5, 0, 0], [0.5, 0, 0.5, 0], [0.5, 0, 0, 0.5]])
    pi = np.array([0.5, 0.5, 0.0, 0.0])
    prob = mt.PursuerProblem(A, Q, pi, pi)
    P = Q.copy()
    P[3] = [0, 0, 0, 1.0]  # stays on 3 for ever; pi_p[3] = 0, so pi_p is still stationary
    M = mt.meeting_times(P, Q)
    W = np.outer(pi, pi)
    assert np.isinf(M[3, :2]).all() and (W[np.isinf(M)] == 0).all()
    want = float(np.sum(W[np.isfinite(M)] * M[np.isfinite(M)]))
    x = prob.from_matrix(P)
    assert prob.objective(x) == pytest.approx(want, rel=1e-12)
    value, grad = prob.value_and_gradient(x)
    assert value == pytest.approx(want, rel=1e-12) and np.isfinite(grad).any()
    assert prob.verify(P).objective == pytest.approx(want, rel=1e-12)


def test_the_hessian_where_zero_weight_pairs_never_meet_is_the_gradients_derivative():
    """At the pursuer above (pairs of zero weight that never meet), the exact Hessian is
    the derivative of the gradient along directions that keep those pairs apart (central
    differences, where the gradient is finite), on the structured path and the m-solve
    path."""
    A = mt.graphs.complete(4)
    Q = np.array([[0.5, 0.5, 0, 0], [0.5, 0.5, 0, 0], [0.5, 0, 0.5, 0], [0.5, 0, 0, 0.5]])
    pi = np.array([0.5, 0.5, 0.0, 0.0])
    prob = mt.PursuerProblem(A, Q, pi, pi, method="dense")
    P = np.array([[0.3, 0.7, 0, 0], [0.6, 0.4, 0, 0], [0.2, 0.3, 0.25, 0.25], [0, 0, 0, 1.0]])
    x = prob.from_matrix(P)
    v = np.where((prob.rows != 3) & (x > 0), np.random.default_rng(0).standard_normal(prob.m),
                 0.0)
    h = 1e-5
    with prob.allowing_infeasible(), np.errstate(invalid="ignore"):
        fd = (prob.value_and_gradient(x + h * v)[1] - prob.value_and_gradient(x - h * v)[1])
        fd /= 2 * h
    ok = np.isfinite(fd)  # (the gradient is +inf on edges into the trap: one-sided)
    assert ok.sum() >= 8
    for structured in (True, False):
        Hv = prob.hessian(x, structured=structured) @ v
        np.testing.assert_allclose(Hv[ok], fd[ok], rtol=1e-5, atol=1e-6 * np.abs(fd[ok]).max())


def test_a_boolean_chain_is_accepted_sparse_as_dense():
    """A 0/1 permutation matrix given as booleans is a chain, dense or sparse (the sparse
    door refused the dtype the dense one accepts); complex entries are refused by both."""
    perm = np.roll(np.eye(4, dtype=bool), 1, axis=1)
    for P in (perm, sp.csr_array(perm)):
        V = mt.validate_chain(P)
        V = V.toarray() if sp.issparse(V) else V
        assert V.dtype == np.float64 and np.array_equal(V, perm.astype(float))
    assert mt.meeting_times(sp.csr_array(perm), perm) == pytest.approx(
        mt.meeting_times(perm.astype(float), perm.astype(float)), nan_ok=True)
    for P in (perm.astype(complex), sp.csr_array(perm.astype(complex))):
        with pytest.raises(mt.InvalidChainError, match="real numeric"):
            mt.validate_chain(P)


def test_the_first_negative_entry_of_a_distribution_is_named():
    with pytest.raises(mt.InvalidDistributionError, match=r"pi\[3\] = -0.2 is negative"):
        mt.check_distribution(np.array([0.0, 0.5, 0.7, -0.2]))
    v = np.array([1.0 + 1e-8, -1e-8])  # exactly at the tolerance: accepted
    assert mt.check_distribution(v, tol=1e-8)[1] == -1e-8


def test_a_sparse_chain_off_by_more_than_rounding_is_rescaled_and_stays_sparse():
    P = sp.csr_array(random_walk(ring(6)) * (1 + 1e-10))
    V = mt.validate_chain(P)
    assert sp.issparse(V) and V.format == "csr"
    np.testing.assert_allclose(V.sum(axis=1), 1.0, rtol=0, atol=1e-15)
    np.testing.assert_allclose(V.toarray(), random_walk(ring(6)), rtol=1e-15)


@pytest.mark.parametrize("graph", ["ring:12", "grid:4x4", "grid:6x6", "complete:6"])
def test_the_sparse_methods_memory_estimate_bounds_what_its_factors_hold(graph):
    """``memory_bytes`` is an upper estimate of the sparse method's peak memory: at least
    the bytes its Kronecker matrix and LU factors hold (8-byte values, 4-byte indices),
    and not more than 64 times that."""
    from meetingtime.linsolve import factorize, get_method

    P = random_walk(mt.graphs.parse_graph(graph))
    n, nnz = P.shape[0], int(np.count_nonzero(P))
    system = factorize(P, P, mt.finite_pairs(P, P), "sparse")
    lu = system._lu
    held = 12 * (nnz * nnz + lu.L.nnz + lu.U.nnz)
    est = get_method("sparse").memory_bytes(n, nnz, nnz)
    assert held <= est <= 64 * held


def test_the_default_memory_budget_is_half_the_physical_memory_or_8_gib(monkeypatch):
    import os

    from meetingtime.linsolve.base import default_memory_limit

    sizes = {"SC_PHYS_PAGES": 1000, "SC_PAGE_SIZE": 4096}
    monkeypatch.setattr(os, "sysconf", lambda name: sizes[name])
    assert default_memory_limit() == 2_048_000

    def unknown(name):
        raise ValueError(name)

    monkeypatch.setattr(os, "sysconf", unknown)
    assert default_memory_limit() == 8 * 2**30


def test_a_meeting_system_checks_the_pursuers_row_sums_unless_told_not_to():
    from meetingtime.meeting import meeting_system

    P, Q = _bad(P3), P3
    with pytest.raises(mt.InvalidChainError, match="row 1 of P_p sums to"):
        meeting_system(P, Q)
    assert meeting_system(P, Q, stochastic=False).n == 3  # an optimizer's infeasible iterate
