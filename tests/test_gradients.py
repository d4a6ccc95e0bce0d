"""Adjoint gradient and exact Hessian-vector product against finite differences."""

from __future__ import annotations

import numpy as np
import pytest
from conftest import random_chain

import meetingtime as mt
from meetingtime.meeting import _value_and_grad, solve_meeting_times


def F_reference(P_p, P_e, pi_p, pi_e):
    """Definition 1 with Theorem 1 (iv) written out densely: the test's own oracle."""
    n = P_p.shape[0]
    E = np.eye(n * n) - np.diag(np.eye(n).ravel(order="F"))
    M = np.linalg.solve(np.eye(n * n) - np.kron(P_e, P_p) @ E, np.ones(n * n))
    return float(np.kron(pi_e, pi_p) @ M)


def grad_at(P_p, P_e, pi_p, pi_e):
    """Our adjoint gradient at a chain for which pi_p need not be stationary (F is a
    function of P_p with the weights held fixed)."""
    return _value_and_grad(solve_meeting_times(P_p, P_e, "dense"), P_e, np.outer(pi_p, pi_e))[1]


def directions(rng, P, k):
    """Random directions on the support of P with zero row sums (P ± hD stays a chain)."""
    S = P > 0
    for _ in range(k):
        D = rng.standard_normal(P.shape) * S
        D -= S * (D.sum(1, keepdims=True) / S.sum(1, keepdims=True))
        yield D


@pytest.mark.parametrize("method", ["dense", "sparse", "krylov"])
@pytest.mark.parametrize("kind", ["dense", "reversible", "sparse"])
def test_gradient_matches_central_differences(method, kind):
    rng = np.random.default_rng(3)
    n = 6
    P_p, P_e = random_chain(rng, n, kind), random_chain(rng, n, "dense")
    pi_p, pi_e = mt.stationary_distribution(P_p), mt.stationary_distribution(P_e)
    F, G = mt.mean_meeting_time_grad(P_p, P_e, pi_p, pi_e, method=method)
    assert F == pytest.approx(F_reference(P_p, P_e, pi_p, pi_e), rel=1e-10)
    h = 1e-6
    for D in directions(rng, P_p, 4):
        fd = (F_reference(P_p + h * D, P_e, pi_p, pi_e)
              - F_reference(P_p - h * D, P_e, pi_p, pi_e)) / (2 * h)
        assert np.sum(G * D) == pytest.approx(fd, rel=1e-6, abs=1e-9)


@pytest.mark.parametrize("method", ["dense", "sparse", "krylov"])
def test_hvp_matches_gradient_differences_and_is_symmetric(method):
    rng = np.random.default_rng(5)
    n = 6
    P_p, P_e = random_chain(rng, n, "dense"), random_chain(rng, n, "reversible")
    pi_p, pi_e = mt.stationary_distribution(P_p), mt.stationary_distribution(P_e)
    D1, D2 = directions(rng, P_p, 2)
    H1 = mt.mean_meeting_time_hvp(P_p, P_e, pi_p, pi_e, D1, method=method)
    H2 = mt.mean_meeting_time_hvp(P_p, P_e, pi_p, pi_e, D2, method=method)
    h = 1e-5
    fd = (grad_at(P_p + h * D1, P_e, pi_p, pi_e) - grad_at(P_p - h * D1, P_e, pi_p, pi_e)) / (2 * h)
    assert np.allclose(H1, fd, rtol=1e-5, atol=1e-6 * np.abs(fd).max())
    assert np.sum(H1 * D2) == pytest.approx(np.sum(H2 * D1), rel=1e-9)


def test_gradient_is_plus_inf_where_an_edge_would_create_a_never_meeting_pair():
    """Pursuer: 0 and 1 absorbing, 2 -> 1.  Evader parked at 1, both weights on node 1.
    Moving pursuer mass 1 -> 0 sends (1, 1) into the never-meeting pair (0, 1): the
    one-sided derivative is +inf; moving it 1 -> 2 costs a finite detour (M[2, 1] = 1)."""
    P_p = np.array([[1.0, 0, 0], [0, 1, 0], [0, 1, 0]])
    P_e = np.eye(3)
    e1 = np.array([0.0, 1.0, 0.0])
    F, G = mt.mean_meeting_time_grad(P_p, P_e, e1, e1)
    assert F == pytest.approx(1.0)
    assert G[1, 0] == np.inf
    assert np.isfinite(G[1, 2]) and np.isfinite(G[1, 1])
    # finite-difference check of the finite entry: F(eps) = 1 + eps * M[2, 1] = 1 + eps
    assert G[1, 2] - G[1, 1] == pytest.approx(1.0)


def test_gradient_of_infinite_objective_is_nan():
    n = 4
    C = np.zeros((n, n))
    C[np.arange(n), (np.arange(n) + 1) % n] = 1
    u = np.full(n, 1 / n)
    F, G = mt.mean_meeting_time_grad(C.T, C, u, u)
    assert F == np.inf and np.all(np.isnan(G))
    with pytest.raises(mt.InvalidChainError, match="infinite"):
        mt.mean_meeting_time_hvp(C.T, C, u, u, np.zeros((n, n)))


@pytest.mark.parametrize("call", ["objective", "value_and_gradient", "hvp", "hessian"])
def test_a_failed_evaluation_counts_as_evaluation_time(call, monkeypatch):
    """``EvalCounters.seconds`` (the results' ``eval_seconds``) includes evaluations that
    raise: an rgg400 trial point whose GMRES failed after 91 s had been booked as the
    optimizer's overhead."""
    import time

    A = mt.graphs.grid(2, 2)
    P_e = A / A.sum(1, keepdims=True)
    pi = np.full(4, 0.25)
    prob = mt.PursuerProblem(A, P_e, pi, pi)
    x = prob.random_feasible(0)

    def slow_failure(*args, **kwargs):
        time.sleep(0.05)
        raise mt.SolverError("GMRES stopped short (injected)")

    monkeypatch.setattr(prob, "_solve", slow_failure)
    args = {"objective": (x,), "value_and_gradient": (x,), "hvp": (x, x), "hessian": (x,)}
    with pytest.raises(mt.SolverError):
        getattr(prob, call)(*args[call])
    assert prob.counters.seconds >= 0.05
