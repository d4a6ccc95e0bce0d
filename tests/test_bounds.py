"""Lower bounds (relaxations.bounds): valid against every feasible pursuer tried, SCIP's
certificate against brute force on n = 3, instances with infinite meeting times."""

from __future__ import annotations

import itertools

import numpy as np
import pytest
from meetingtime.relaxations import available_bound_methods, lower_bound, make_evader
from meetingtime.relaxations.bounds._common import hunter_bound, union_value
from meetingtime.relaxations.bounds.hunter import q_coefficients
from meetingtime.solvers import design_pursuer

import meetingtime as mt
from meetingtime import PursuerProblem, graphs


def _problem(graph, evader, uniform=False):
    ev = make_evader(evader, graph)
    n = graph.shape[0]
    pi_p = np.full(n, 1.0 / n) if uniform else ev.pi
    return PursuerProblem(graph, ev.P, ev.pi, pi_p)


INSTANCES = [
    ("ring4-rw", lambda: _problem(graphs.ring(4), "rw")),
    ("ring4-tour", lambda: _problem(graphs.ring(4), "tour")),  # some pursuers: F = inf
    ("complete4-rw", lambda: _problem(graphs.complete(4), "rw")),
    ("grid2x3-entropy", lambda: _problem(graphs.grid(2, 3), "entropy")),
    ("grid2x3-rw", lambda: _problem(graphs.grid(2, 3), "rw")),
]


def _objectives(prob, k=30):
    vals = []
    for s in range(k):
        ver = prob.verify(prob.to_matrix(prob.random_feasible(s, spread=6.0)))
        assert ver.feasible
        vals.append(ver.objective)
    sqp = design_pursuer(prob, method="sqp", qp_solver="daqp", starts=3)
    vals.append(sqp.objective)
    return np.array(vals), sqp.P


@pytest.mark.parametrize("name,make", INSTANCES, ids=[i[0] for i in INSTANCES])
def test_every_bound_is_below_every_feasible_pursuer(name, make):
    prob = make()
    vals, P_sqp = _objectives(prob)
    finite = vals[np.isfinite(vals)]
    lowest = finite.min()
    # (OBBT's 60 s default is cut to 15 s, two rounds on the 2 x 3 grid: every truncation
    # of the tightening is a valid bound, which is what is tested)
    limits = {"scip": 5, "rlt-obbt": 15}
    got = {}
    for method in available_bound_methods():
        kw = {"time_limit": limits[method]} if method in limits else {}
        r = got[method] = lower_bound(prob, method, incumbent=P_sqp, **kw)
        assert r.lower_bound <= lowest * (1 + 1e-6), (method, r.lower_bound, lowest)
        assert r.upper_bound <= lowest * (1 + 1e-9)  # the incumbent is re-verified
        assert np.isfinite(r.lower_bound) and r.lower_bound >= 1.0, (method, r)
    if "rlt-obbt" in got and "rlt" in got:  # tightening never loosens the RLT bound
        assert got["rlt-obbt"].lower_bound >= got["rlt"].lower_bound * (1 - 1e-6)


def test_tour_evader_has_infinite_pursuers_and_bounds_survive():
    prob = INSTANCES[1][1]()
    T = prob.P_e  # same tour as the evader: agents started apart never meet
    assert np.isinf(prob.verify(T).objective)
    r = lower_bound(prob, "hunter", incumbent=None)  # cheap incumbent: stationary etc.
    assert np.isfinite(r.upper_bound) and r.lower_bound <= r.upper_bound


def test_hunter_inequality_on_capture_curves():
    """P(T <= t) <= t s - (t - 1) q(P) for every pursuer, checked on the exact capture
    distribution; q(P) recomputed from the chain."""
    prob = _problem(graphs.grid(2, 3), "rw")
    s = float(prob.pi_p @ prob.pi_e)
    c = q_coefficients(prob)
    for seed in range(10):
        x = prob.random_feasible(seed)
        P = prob.to_matrix(x)
        q = float(c @ x)
        w = prob.pi_p * prob.pi_e
        assert q == pytest.approx(float(np.sum(w[:, None] * P * prob.P_e)))
        cdf = mt.capture_probability(P, prob.P_e, horizon=40,
                                     start=np.outer(prob.pi_p, prob.pi_e))
        t = np.arange(1, 41)
        assert np.all(cdf <= t * s - (t - 1) * q + 1e-12)
        assert prob.verify(P).objective >= hunter_bound(s, q) - 1e-9


def test_closed_forms():
    for n in (3, 5, 8):
        assert union_value(1.0 / n) == pytest.approx((n + 1) / 2)
        assert hunter_bound(1.0 / n, 0.0) == pytest.approx((n + 1) / 2)
    assert hunter_bound(0.2, 0.05) > hunter_bound(0.2, 0.0)


def test_rlt_proves_the_complete_graph_lemma_and_union_certifies_fast():
    prob = _problem(graphs.complete(5), "rw")
    r = lower_bound(prob, "rlt")
    assert r.lower_bound == pytest.approx(5.0, rel=1e-6) and r.certified
    fast = _problem(graphs.ring(5), "fast")
    r = lower_bound(fast, "union")  # the stationary pursuer attains (n+1)/2
    assert r.certified and r.lower_bound == pytest.approx(3.0)


@pytest.mark.skipif("scip" not in available_bound_methods(), reason="pyscipopt missing")
def test_scip_certificate_matches_brute_force_on_three_nodes():
    """Uniform pi_p on 3 nodes: the feasible pursuers are the doubly stochastic matrices,
    convex combinations of the 6 permutation matrices; a grid of step 1/8 on the weights
    (1,287 chains) is enumerated. SCIP's certified optimum must be below every grid value
    and within the grid's resolution of the best one."""
    rng = np.random.default_rng(3)
    A = graphs.complete(3)
    W = rng.random((3, 3)) + 0.2
    P_e = W / W.sum(1, keepdims=True)
    pi_e = mt.stationary_distribution(P_e)
    prob = PursuerProblem(A, P_e, pi_e, np.full(3, 1 / 3))
    perms = [np.eye(3)[list(p)] for p in itertools.permutations(range(3))]
    N, best = 8, np.inf
    for c in itertools.product(range(N + 1), repeat=5):
        if sum(c) > N:
            continue
        lam = np.array([*c, N - sum(c)]) / N
        P = sum(l * Q for l, Q in zip(lam, perms, strict=True))
        f = prob.verify(P).objective
        best = min(best, f)
    r = lower_bound(prob, "scip", time_limit=120)
    assert r.certified, r
    assert r.lower_bound <= best * (1 + 1e-6)
    assert r.upper_bound <= best * (1 + 1e-6)
    # the grid's best is near the certified optimum (resolution 1/8 of a 4-dim polytope)
    assert best <= r.upper_bound * 1.05
