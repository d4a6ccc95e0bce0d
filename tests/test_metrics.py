"""The bench metrics by hand: each rule of ``bench.metrics`` on a table small enough to
score on paper (success against the best known, a certified optimum, the preset's gap,
charged time, the correct rate, shifted geometric means, performance and data profiles)."""

from __future__ import annotations

import math

import numpy as np
import pandas as pd
import pytest
from meetingtime.bench.metrics import (
    DEFAULT_SHIFT,
    data_profile,
    performance_profile,
    score,
    shifted_geomean,
    solve_time_from_trace,
    summarize,
)


def _table(rows: list[dict]) -> pd.DataFrame:
    base = {"suite": "s", "instance": "i", "kind": "design", "settings": "default",
            "status": "ok", "found": True, "feasible": True, "objective": 10.0,
            "solve_seconds": 1.0, "time_limit": 60.0, "settings_spec": {"gap": 1e-6},
            "max_residual": 0.0}
    return pd.DataFrame([{**base, **r} for r in rows])


RUNS = [
    {"method": "best", "objective": 10.0, "solve_seconds": 2.0},
    {"method": "close", "objective": 10.000001, "solve_seconds": 4.0},   # gap 1e-7
    {"method": "far", "objective": 11.0},                                 # gap 0.1
    {"method": "late", "status": "timeout", "objective": np.nan, "solve_seconds": np.nan},
    {"method": "liar", "feasible": False, "objective": 5.0},              # found, infeasible
    {"method": "shy", "found": False, "objective": 10.0, "solve_seconds": np.nan},
]


def test_success_is_verified_feasibility_within_the_gap_of_the_best_known():
    df = score(_table(RUNS)).set_index("method")
    assert (df["best_known"] == 10.0).all()  # the liar's 5.0 is not feasible: not the best
    assert df.loc["close", "gap"] == pytest.approx(1e-7)
    assert df.loc["far", "gap"] == pytest.approx(0.1)
    assert np.isnan(df.loc["liar", "gap"]) and np.isnan(df.loc["late", "gap"])
    assert df["success"].to_dict() == {"best": True, "close": True, "far": False,
                                       "late": False, "liar": False, "shy": True}
    assert df["correct"].to_dict() == {"best": True, "close": True, "far": False,
                                       "late": False, "liar": False, "shy": False}
    assert df["certified"].tolist() == [False] * 6  # (pandas' all/any skip None: compare)


def test_failures_are_charged_the_time_limit_and_successes_their_time():
    df = score(_table(RUNS)).set_index("method")
    assert df.loc["best", "charged_seconds"] == 2.0
    assert df.loc["far", "charged_seconds"] == 60.0
    assert df.loc["late", "charged_seconds"] == 60.0
    assert df.loc["shy", "charged_seconds"] == 60.0  # a success without a time: the limit


def test_the_presets_gap_decides_success():
    loose = [{**r, "settings_spec": {"gap": 0.2}} for r in RUNS]
    df = score(_table(loose)).set_index("method")
    assert df.loc["far", "success"]
    no_spec = [{**r, "settings_spec": None} for r in RUNS]  # the default gap, 1e-6
    df = score(_table(no_spec)).set_index("method")
    assert df.loc["close", "success"] and not df.loc["far", "success"]


def test_a_certified_optimum_replaces_the_best_run_and_others_are_ignored():
    known = pd.DataFrame([
        {"suite": "s", "instance": "i", "certified": True, "upper_bound": 9.99999999},
        {"suite": "s", "instance": "j", "certified": False, "upper_bound": 1.0},
        {"suite": "s", "instance": "k", "certified": True, "upper_bound": np.inf},
    ])
    rows = [*RUNS, {"method": "best", "instance": "j", "objective": 3.0},
            {"method": "best", "instance": "k", "objective": 4.0}]
    df = score(_table(rows), known)
    i = df[df["instance"] == "i"].set_index("method")
    assert (i["best_known"] == 9.99999999).all() and i["certified"].tolist() == [True] * 6
    assert i.loc["best", "success"] and not i.loc["far", "success"]
    assert df.loc[df["instance"] == "j", "best_known"].item() == 3.0
    assert df.loc[df["instance"] == "j", "certified"].item() is False
    assert df.loc[df["instance"] == "k", "best_known"].item() == 4.0


def test_instances_and_suites_are_scored_apart():
    rows = [{"method": "a", "objective": 10.0}, {"method": "a", "instance": "j",
                                                 "objective": 20.0},
            {"method": "b", "suite": "t", "objective": 30.0}]
    df = score(_table(rows))
    assert df["best_known"].tolist() == [10.0, 20.0, 30.0] and df["success"].all()


def test_a_linsolve_instance_is_judged_against_its_most_accurate_run():
    rows = [{"method": "rough", "kind": "linsolve", "objective": 10.1, "max_residual": 1e-4},
            {"method": "exact", "kind": "linsolve", "objective": 10.0, "max_residual": 1e-14},
            {"method": "wrong", "kind": "linsolve", "objective": 9.0, "max_residual": 1e-2}]
    df = score(_table(rows)).set_index("method")
    assert (df["best_known"] == 10.0).all()
    assert df["success"].to_dict() == {"rough": False, "exact": True, "wrong": False}


@pytest.mark.parametrize("kind", ["qp", "accuracy", "fuzz", "mutation"])
def test_runs_without_an_objective_succeed_by_their_own_check(kind):
    rows = [{"method": "pass", "kind": kind, "objective": np.nan},
            {"method": "fail", "kind": kind, "objective": np.nan, "feasible": False}]
    df = score(_table(rows)).set_index("method")
    assert df["success"].to_dict() == {"pass": True, "fail": False}


def test_an_empty_table_gets_the_score_columns():
    df = score(_table([]).iloc[0:0])
    for c in ("best_known", "gap", "success", "correct", "charged_seconds", "certified"):
        assert c in df.columns
    assert df.empty


def test_the_summary_counts_each_rate_and_status():
    rows = [*RUNS, {"method": "far", "status": "crash", "objective": np.nan},
            {"method": "far", "status": "error", "objective": np.nan}]
    s = summarize(score(_table(rows))).set_index("method")
    assert s.loc["liar", "found_pct"] == 100 and s.loc["liar", "success_pct"] == 0
    assert s.loc["liar", "correct_pct"] == 0
    assert s.loc["shy", "found_pct"] == 0 and s.loc["shy", "success_pct"] == 100
    assert np.isnan(s.loc["shy", "correct_pct"])  # nothing claimed: no correct rate
    assert s.loc["far", "runs"] == 3 and s.loc["far", "crashes"] == 1
    assert s.loc["far", "errors"] == 1 and s.loc["late", "timeouts"] == 1
    assert s.loc["far", "median_gap"] == pytest.approx(0.1)
    assert s.loc["far", "max_gap"] == pytest.approx(0.1)
    assert np.isnan(s.loc["late", "median_gap"]) and np.isnan(s.loc["late", "max_gap"])
    assert s.loc["best", "sgm_seconds"] == pytest.approx(2.0)
    assert s["sgm_ratio"].min() == 1.0
    assert s.loc["close", "sgm_ratio"] == pytest.approx(4.0 / 2.0)


def test_the_summary_keeps_settings_apart():
    rows = [{"method": "m", "solve_seconds": 1.0},
            {"method": "m", "settings": "high", "solve_seconds": 3.0}]
    s = summarize(score(_table(rows)))
    assert s["settings"].tolist() == ["default", "high"]
    assert s["sgm_ratio"].tolist() == [1.0, 1.0]  # each the best of its own settings


def test_the_shifted_geometric_mean_by_hand():
    assert shifted_geomean([2.0, 2.0, 2.0]) == pytest.approx(2.0)
    a, b, s = 1.0, 4.0, DEFAULT_SHIFT
    assert shifted_geomean([a, b]) == pytest.approx(math.sqrt((a + s) * (b + s)) - s)
    assert shifted_geomean([0.0, 10.0], shift=10.0) == pytest.approx(math.sqrt(200) - 10)
    assert math.isnan(shifted_geomean([]))
    for bad in ([-1.0], [np.inf], [np.nan]):
        with pytest.raises(ValueError, match="finite and nonnegative"):
            shifted_geomean(bad)


def test_the_performance_profile_by_hand():
    """Instances p, q, r; method a is best on p and q, b on r; c fails r."""
    times = {"a": {"p": 1.0, "q": 2.0, "r": 8.0}, "b": {"p": 2.0, "q": 6.0, "r": 4.0},
             "c": {"p": 1.0, "q": 2.0, "r": np.inf}}
    rho = performance_profile(times, [1.0, 2.0, 3.0, 100.0])
    np.testing.assert_allclose(rho["a"], [2 / 3, 1, 1, 1])
    np.testing.assert_allclose(rho["b"], [1 / 3, 2 / 3, 1, 1])
    np.testing.assert_allclose(rho["c"], [2 / 3, 2 / 3, 2 / 3, 2 / 3])
    rho = performance_profile({"a": {"p": 1.0}, "b": {}}, [1.0])
    assert rho["a"].tolist() == [1.0] and rho["b"].tolist() == [0.0]


def test_the_data_profile_and_the_convergence_test_by_hand():
    trace = [(0.5, 20.0), (1.0, 12.0), (3.0, 10.5), (9.0, 10.0)]
    # f0 = 30, f_L = 10: tau = 0.1 asks f <= 12, tau = 0.01 f <= 10.2
    assert solve_time_from_trace(trace, 30.0, 10.0, 0.1) == 1.0
    assert solve_time_from_trace(trace, 30.0, 10.0, 0.01) == 9.0
    assert solve_time_from_trace(trace, 30.0, 9.0, 0.01) == np.inf
    assert solve_time_from_trace(None, 30.0, 10.0, 0.1) == np.inf
    assert solve_time_from_trace(trace, np.inf, 10.0, 0.1) == np.inf
    assert solve_time_from_trace(trace, 30.0, np.nan, 0.1) == np.inf
    assert solve_time_from_trace(trace, 5.0, 10.0, 0.1) == 9.0  # f0 below f_L: f <= f_L
    # a start within 1 of the best: f0 = 10.5, f_L = 10, tau = 0.5 asks f <= 10.25
    assert solve_time_from_trace(trace, 10.5, 10.0, 0.5) == 9.0
    d = data_profile({"a": {"p": 1.0, "q": 5.0}, "b": {"p": np.inf, "q": 2.0}},
                     [0.5, 1.0, 2.0, 5.0])
    np.testing.assert_allclose(d["a"], [0, 0.5, 0.5, 1.0])
    np.testing.assert_allclose(d["b"], [0, 0, 0.5, 0.5])


def test_profiles_at_their_edges():
    """One instance (a fraction of 0 or 1), sub-second times (ratios to the best, not to
    one second), no methods at all."""
    d = data_profile({"a": {"p": 1.0}, "b": {}}, [0.5, 2.0])
    np.testing.assert_allclose(d["a"], [0.0, 1.0])
    np.testing.assert_allclose(d["b"], [0.0, 0.0])
    rho = performance_profile({"a": {"p": 0.01, "q": 0.2}, "b": {"p": 0.02, "q": 0.1}},
                              [1.0, 1.5, 2.0])
    np.testing.assert_allclose(rho["a"], [0.5, 0.5, 1.0])
    np.testing.assert_allclose(rho["b"], [0.5, 0.5, 1.0])
    assert performance_profile({}, [1.0]) == {}


def test_the_convergence_test_at_its_edges():
    """A target met exactly counts; with ``f_L = 0`` there is no relative slack; the
    reduction asked for is of ``f0 - f_L`` even when that is below one."""
    trace = [(1.0, 7.0), (2.0, 5.0), (3.0, 4.0)]
    assert solve_time_from_trace(trace, 10.0, 0.0, 0.5) == 2.0  # f = 5 = target exactly
    assert solve_time_from_trace(trace, 10.0, 0.0, 0.4) == 3.0
    small = [(1.0, 10.15), (2.0, 10.05)]
    assert solve_time_from_trace(small, 10.5, 10.0, 0.2) == 2.0  # target 10.1, not 10.2


def test_an_instance_without_a_verified_run_has_no_best_known_and_no_success():
    rows = [{"method": "a", "feasible": False}, {"method": "b", "status": "crash",
                                                 "objective": np.nan}]
    df = score(_table(rows))
    assert df["best_known"].isna().all() and df["gap"].isna().all()
    assert df["success"].tolist() == [False, False]
    assert df["charged_seconds"].tolist() == [60.0, 60.0]


def test_the_correct_rate_is_correct_over_found_and_the_summary_keeps_the_order_of_runs():
    rows = [{"method": "zeta", "objective": 10.0}, {"method": "zeta", "objective": 12.0},
            {"method": "alpha", "objective": 10.0, "solve_seconds": 0.5}]
    s = summarize(score(_table(rows)), shift=1.0)
    assert s["method"].tolist() == ["zeta", "alpha"]  # as they first appear, not sorted
    z = s.set_index("method").loc["zeta"]
    assert z["correct_pct"] == 50.0 and z["success_pct"] == 50.0
    # zeta's charged times: 1.0 (success) and 60.0 (a failure): shift 1 s
    assert z["sgm_seconds"] == pytest.approx(math.sqrt((1.0 + 1.0) * (60.0 + 1.0)) - 1.0)
    assert s.set_index("method").loc["alpha", "correct_pct"] == 100.0


def test_a_preset_without_a_gap_uses_the_default_gap():
    rows = [{"method": "a", "objective": 10.0, "settings_spec": {"tol": 1e-8}},
            {"method": "b", "objective": 10.000001, "settings_spec": {"tol": 1e-8}},
            {"method": "c", "objective": 10.0001, "settings_spec": {"tol": 1e-8}}]
    df = score(_table(rows)).set_index("method")
    assert df["success"].to_dict() == {"a": True, "b": True, "c": False}
