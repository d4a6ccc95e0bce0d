"""The certificates and the scoring, at the points where a plausible bug hides: the KKT
residual at infeasible points, the success rate of a method that lies, and the union bound
where ``1/s`` is not an integer (each test kills a mutant that survived the suite)."""

from __future__ import annotations

import math

import numpy as np
import pandas as pd
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from meetingtime.bench.metrics import score, summarize
from meetingtime.relaxations import lower_bound
from meetingtime.relaxations.bounds._common import union_value
from meetingtime.solvers import build_problem


def _violations(prob, x):
    P = prob.to_matrix(x)
    return {"rows": float(np.abs(P.sum(axis=1) - 1).max()),
            "stationarity": float(np.abs(prob.pi_p @ P - prob.pi_p).max()),
            "signs": float(max(0.0, -x.min()))}


def test_the_kkt_residual_of_half_the_optimal_tour_is_its_row_violation():
    prob = build_problem("ring:5", "rw")
    T = np.roll(np.eye(5), 1, axis=1) + 0.0  # the optimal pursuer (Table I): a tour
    assert prob.kkt_residual(prob.from_matrix(T)) < 1e-10
    half = prob.from_matrix(0.5 * T)  # stationary direction kept, rows sum to 1/2
    assert prob.kkt_residual(half) >= 0.5


@settings(max_examples=25, deadline=None)
@given(seed=st.integers(0, 10**6), kind=st.sampled_from(["scale", "shift", "negative"]),
       size=st.floats(1e-3, 0.4))
def test_the_kkt_residual_is_at_least_every_constraint_violation(seed, kind, size):
    prob = build_problem("grid:2x3", "rw")
    rng = np.random.default_rng(seed)
    x = prob.random_feasible(seed)
    if kind == "scale":  # rows off
        x = x * (1 + size)
    elif kind == "shift":  # stationarity (and rows) off
        x = x + size * rng.random(x.size) / x.size
    else:  # a negative entry
        x = x.copy()
        x[rng.integers(x.size)] = -size
    kkt = prob.kkt_residual(x)
    for name, v in _violations(prob, x).items():
        assert kkt >= v - 1e-12, f"KKT residual {kkt} below the {name} violation {v}"


def _runs(found, feasible):
    n = len(found)
    return pd.DataFrame({
        "suite": ["s"] * n, "instance": ["i"] * n, "kind": ["design"] * n,
        "method": ["liar"] * n, "settings": ["default"] * n, "status": ["ok"] * n,
        "found": found, "feasible": feasible, "objective": [1.0] * n,
        "solve_seconds": [0.1] * n, "time_limit": [10.0] * n,
        "settings_spec": [{"gap": 1e-6}] * n})


def test_a_method_that_claims_success_with_unverified_chains_scores_zero():
    good = _runs([True], [True]).assign(method="honest")
    liar = _runs([True, True, True], [False, False, False])
    summ = summarize(score(pd.concat([good, liar], ignore_index=True))).set_index("method")
    assert summ.loc["liar", "found_pct"] == 100
    assert summ.loc["liar", "success_pct"] == 0
    assert summ.loc["liar", "correct_pct"] == 0
    assert summ.loc["honest", "success_pct"] == 100


@pytest.mark.parametrize("s", [0.3, 1 / 3.5, 0.07, 0.45, 0.2000001])
def test_the_union_bound_against_its_closed_form(s):
    """``sum_{t>=0} (1 - t s)_+ = (K + 1) - s K (K + 1) / 2`` with ``K = floor(1/s)``."""
    K = math.floor(1 / s)
    assert union_value(s) == pytest.approx((K + 1) - s * K * (K + 1) / 2, rel=1e-12)


def test_the_union_bound_of_a_problem_whose_reciprocal_is_not_an_integer():
    prob = build_problem("grid:2x3", "rw")  # the RW evader's pi is not uniform
    s = float(prob.pi_p @ prob.pi_e)
    assert abs(1 / s - round(1 / s)) > 0.1
    K = math.floor(1 / s)
    r = lower_bound(prob, method="union")
    assert r.lower_bound == pytest.approx((K + 1) - s * K * (K + 1) / 2, rel=1e-12)


# --- the bound methods' shared certificate logic, by hand --------------------------------

from meetingtime.relaxations.bounds._common import (  # noqa: E402
    CERTIFY_GAP,
    BoundResult,
    automorphisms,
    conic_outcome,
    finish,
    hunter_bound,
    incumbent_chain,
    m_bounds,
)


def test_the_union_and_hunter_bounds_by_hand():
    assert union_value(0.3) == pytest.approx(1 + 0.7 + 0.4 + 0.1)
    assert union_value(0.25) == pytest.approx(1 + 0.75 + 0.5 + 0.25)
    assert union_value(1.0) == 1.0 and union_value(0.0) == math.inf
    assert union_value(-0.1) == math.inf
    # s = 0.3, q = 0.1: terms 1 - 0.3 t + 0.1 (t - 1) = 0.7, 0.5, 0.3, 0.1, then negative
    assert hunter_bound(0.3, 0.1) == pytest.approx(1 + 0.7 + 0.5 + 0.3 + 0.1)
    assert hunter_bound(0.3, 0.0) == pytest.approx(union_value(0.3))
    assert hunter_bound(0.0, 0.0) == math.inf and hunter_bound(-1.0, 0.0) == math.inf
    assert hunter_bound(0.3, 0.3) == math.inf  # met agents stay together; else never meet
    assert hunter_bound(1.0, 1.0) == 1.0


def test_valid_bounds_on_the_meeting_times():
    prob = build_problem("ring:5", "rw")
    lo, hi = m_bounds(prob, 7.0)
    W = np.outer(prob.pi_p, prob.pi_e)
    np.testing.assert_array_equal(lo, np.ones((5, 5)))
    np.testing.assert_allclose(hi, 1 + 6.0 / W)
    from meetingtime import PursuerProblem
    from meetingtime.graphs import complete

    pi = np.array([0.5, 0.5, 0.0, 0.0])  # an evader with transient states 2 and 3
    A = complete(4)
    Q = np.array([[0.5, 0.5, 0, 0], [0.5, 0.5, 0, 0], [0.5, 0, 0.5, 0], [0.5, 0, 0, 0.5]])
    _, hi = m_bounds(PursuerProblem(A, Q, pi, np.full(4, 0.25)), 7.0)
    assert np.isinf(hi[:, 2:]).all() and np.isfinite(hi[:, :2]).all()


@pytest.mark.parametrize("status, value, expect", [
    ("optimal", 4.0, (4.0 * (1 - 1e-3), "optimal")),
    ("optimal_inaccurate", 4.0, (4.0 * (1 - 1e-3), "optimal_inaccurate")),
    ("infeasible", None, (9.0, "infeasible: nothing beats the incumbent")),
    ("infeasible_inaccurate", None, (9.0, "infeasible: nothing beats the incumbent")),
    ("optimal", None, (-math.inf, "optimal")),
    ("unbounded", 4.0, (-math.inf, "unbounded")),
])
def test_a_conic_solvers_outcome_is_a_bound_only_when_it_is_one(status, value, expect):
    lb, st = conic_outcome(status, value, 9.0, 1e-3)
    assert lb == pytest.approx(expect[0]) and st == expect[1]


def test_finish_certifies_exactly_up_to_the_gap_and_never_an_inaccurate_optimum():
    prob = build_problem("ring:5", "rw")
    T = np.roll(np.eye(5), 1, axis=1)
    F = prob.verify(T).objective
    r = finish(prob, BoundResult("x", F * (1 - CERTIFY_GAP) + 1e-12, P=T, status="optimal"))
    assert r.upper_bound == pytest.approx(F) and r.certified
    assert r.gap == pytest.approx((F - r.lower_bound) / F)
    r = finish(prob, BoundResult("x", F * (1 - 2 * CERTIFY_GAP), P=T, status="optimal"))
    assert not r.certified
    r = finish(prob, BoundResult("x", F, P=T, status="optimal_inaccurate"))
    assert r.gap == 0.0 and not r.certified
    r = finish(prob, BoundResult("x", F * 1.01, P=T, status="optimal"))
    assert "numerical error" in r.status
    r = finish(prob, BoundResult("x", F * 1.0000001, P=T, status="optimal"))
    assert "numerical error" not in r.status
    r = finish(prob, BoundResult("x", 2.0, upper_bound=F - 1, P=T))  # a better given bound
    assert r.upper_bound == F - 1
    r = finish(prob, BoundResult("x", -math.inf, P=None))
    assert r.gap == math.inf and not r.certified
    r = finish(prob, BoundResult("x", 1.0, P=0.5 * T))  # an infeasible P is no incumbent
    assert r.upper_bound == math.inf and r.gap == math.inf
    s = r.summary()
    assert s["method"] == "x" and s["lower_bound"] == 1.0


def test_the_incumbent_is_the_best_verified_candidate():
    prob = build_problem("ring:5", "rw")
    T = np.roll(np.eye(5), 1, axis=1)
    P, F = incumbent_chain(prob, T)
    assert P is not None and F == pytest.approx(prob.verify(T).objective)
    P, F = incumbent_chain(prob)  # the identity, the time reversal, the max-entropy chain
    cands = [np.eye(5), prob.P_e.T]
    assert F <= min(prob.verify(C).objective for C in cands) + 1e-12
    assert F == pytest.approx(prob.verify(P).objective)


def test_the_automorphisms_of_the_ring_are_its_dihedral_group():
    prob = build_problem("ring:5", "rw")
    auts = automorphisms(prob)
    assert len(auts) == 10
    assert sorted(tuple(a) for a in auts)[0] == (0, 1, 2, 3, 4)
    assert len(automorphisms(prob, limit=3)) == 3
    fast = build_problem("ring:5", "tour")  # a one-way tour: rotations only
    assert len(automorphisms(fast)) == 5
