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
