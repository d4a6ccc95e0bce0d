"""Landscape symmetries of the pursuer problem (meetingtime.symmetry) and the SQP restricted
to a symmetry's fixed subspace."""

from __future__ import annotations

import numpy as np
import pytest
from conftest import normalise
from hypothesis import given, settings
from hypothesis import strategies as st
from meetingtime.relaxations import make_evader
from meetingtime.solvers import design_pursuer

import meetingtime as mt
from meetingtime import graphs
from meetingtime.symmetry import landscape_symmetries, symmetry_classes


def problem(graph, evader="rw"):
    A = graphs.parse_graph(graph)
    ev = make_evader(evader, A)
    return mt.PursuerProblem(A, ev.P, ev.pi, ev.pi)


def reverse(P, pi):  # the formula itself, independent of mt.time_reversal
    return (P.T * pi[None, :]) / pi[:, None]


def test_time_reversal_is_a_stochastic_involution_fixing_reversible_chains():
    rng = np.random.default_rng(4)
    P = normalise(0.05 + rng.random((6, 6)))
    pi = mt.stationary_distribution(P)
    R = mt.time_reversal(P, pi)
    assert np.allclose(R.sum(1), 1) and np.allclose(pi @ R, pi)
    assert np.allclose(mt.time_reversal(R, pi), P)
    assert not np.allclose(R, P)
    Q = mt.random_walk(graphs.parse_graph("grid:3x3"))
    piq = mt.stationary_distribution(Q)
    assert np.allclose(mt.time_reversal(Q, piq), Q, atol=1e-15)


@settings(max_examples=30, deadline=None)
@given(n=st.integers(2, 7), seed=st.integers(0, 2**31 - 2))
def test_time_reversal_of_both_chains_keeps_the_mean_meeting_time(n, seed):
    # the stationarity argument of meetingtime.symmetry, for non-reversible evaders too
    rng = np.random.default_rng(seed)
    P_p = normalise(0.05 + rng.random((n, n)) * (rng.random((n, n)) < 0.7) + np.eye(n))
    P_e = normalise(0.05 + rng.random((n, n)))
    pi_p, pi_e = mt.stationary_distribution(P_p), mt.stationary_distribution(P_e)
    F = mt.mean_meeting_time(P_p, P_e, pi_p, pi_e)
    F_rev = mt.mean_meeting_time(reverse(P_p, pi_p), reverse(P_e, pi_e), pi_p, pi_e)
    assert F_rev == pytest.approx(F, rel=1e-10)
    # and the reversal of the pursuer alone does change F in general (the test can fail)
    if n >= 3:
        F_one = mt.mean_meeting_time(reverse(P_p, pi_p), P_e, pi_p, pi_e)
        # (unless one chain is reversible: the draw with no off-diagonal mask left gives a
        # pursuer with equal off-diagonal entries per row, reversible)
        assert not np.isclose(F_one, F, rtol=1e-10) or np.allclose(P_e, reverse(P_e, pi_e)) \
            or np.allclose(P_p, reverse(P_p, pi_p))


@settings(max_examples=15, deadline=None)
@given(graph=st.sampled_from(["grid:3x3", "grid:3x4", "ring:5", "ring:6", "complete:4",
                              "grid:4x4"]),
       evader=st.sampled_from(["rw", "entropy"]), seed=st.integers(0, 2**31 - 2))
def test_every_landscape_symmetry_keeps_F_and_feasibility(graph, evader, seed):
    prob = problem(graph, evader)
    syms = landscape_symmetries(prob)
    assert syms and any(s.reversal for s in syms)  # reversible evaders: reversal at least
    x = prob.random_feasible(seed)
    F = prob.objective(x)
    for s in syms:
        Tx = s.apply(x)
        assert np.allclose(s.apply(Tx), x, atol=1e-13)               # an involution
        assert max(prob.feasibility(Tx).values()) < 1e-12
        assert prob.objective(Tx) == pytest.approx(F, rel=1e-10)
        xs = s.symmetrize(x)
        assert s.asymmetry(xs) < 1e-13
        S = s.basis
        assert np.allclose(S @ s.coordinates(xs), xs, atol=1e-14)
        assert np.all(S.data > 0) and np.all(np.diff(S.indptr) == 1)


def test_a_nonsymmetric_map_is_not_a_symmetry():
    # the evader's own chain must be preserved: a random non-symmetric evader on the 3 x 3
    # grid leaves only the maps that fix it (here: none, so no symmetry at all)
    A = graphs.parse_graph("grid:3x3")
    rng = np.random.default_rng(0)
    P_e = normalise(np.where(A, 0.1 + rng.random(A.shape), 0.0))
    pi = mt.stationary_distribution(P_e)
    prob = mt.PursuerProblem(A, P_e, pi, pi)
    assert landscape_symmetries(prob) == []
    x = prob.random_feasible(0)
    Rx = prob.from_matrix(reverse(prob.to_matrix(x), prob.pi_p))
    assert not np.isclose(prob.objective(Rx), prob.objective(x), rtol=1e-8)


@pytest.mark.parametrize("graph,count,classes", [
    ("grid:4x4", 11, 7),   # D4: 5 involutions, each with and without reversal, + reversal
    ("ring:6", 15, 7),     # D6: 7 involutions (two classes of reflections, the half turn)
    ("grid:3x4", 7, 7),    # D2: 3 involutions, pairwise non-conjugate
])
def test_symmetry_counts_follow_the_automorphism_groups(graph, count, classes):
    prob = problem(graph)
    syms = landscape_symmetries(prob)
    assert len(syms) == count
    assert len(symmetry_classes(prob, syms)) == classes


def test_restricted_sqp_stays_symmetric_and_is_a_kkt_point_of_the_whole_problem():
    prob = problem("grid:4x4")
    for s in symmetry_classes(prob):
        res = design_pursuer(prob, method="sqp", qp_solver="daqp",
                             x0=prob.random_feasible(3), tol=1e-8, symmetry=s)
        x = prob.from_matrix(res.P)
        assert res.verification.feasible
        assert s.asymmetry(x) < 1e-10
        # certified by the whole problem's residual, recomputed here
        assert prob.kkt_residual(x) <= 1e-7
        assert res.objective == pytest.approx(prob.objective(x), rel=1e-12)


def test_restriction_can_only_lose_against_the_whole_problem_from_a_symmetric_start():
    # the restricted minimum is feasible for the whole problem: a whole-problem local solve
    # from it cannot end higher (the method is monotone)
    prob = problem("grid:4x4")
    s = next(c for c in symmetry_classes(prob) if c.name == "reversal")
    r1 = design_pursuer(prob, method="sqp", qp_solver="daqp", x0=prob.random_feasible(5),
                        tol=1e-8, symmetry=s)
    r2 = design_pursuer(prob, method="sqp", qp_solver="daqp", x0=r1.P, tol=1e-8)
    assert r2.objective <= r1.objective * (1 + 1e-12)
    # the reversible subspace does not hold the optimum of the 4 x 4 grid (17.36593130,
    # design.md): restricted to it the search ends strictly higher
    assert r1.objective > 17.3659313 * (1 + 1e-4)


def test_bad_symmetry_options_raise():
    prob = problem("grid:3x3")
    with pytest.raises(mt.InvalidOptionError):
        landscape_symmetries(prob, limit=0)
    for tol in (0.0, -1e-12, float("nan")):
        with pytest.raises(mt.InvalidOptionError):
            landscape_symmetries(prob, tol=tol)
    other = landscape_symmetries(problem("grid:4x4"))[0]
    with pytest.raises(mt.InvalidOptionError):
        design_pursuer(prob, method="sqp", qp_solver="daqp", symmetry=other)
    with pytest.raises(mt.InvalidOptionError):
        design_pursuer(prob, method="sqp", qp_solver="daqp", symmetry="g1")
    own = landscape_symmetries(prob)[0]
    with pytest.raises(mt.InvalidOptionError, match="record_qps"):
        design_pursuer(prob, method="sqp", qp_solver="daqp", symmetry=own, record_qps=True)


def test_cli_lists_the_classes_and_solves_on_a_fixed_subspace(capsys):
    import json

    from meetingtime.cli import main

    assert main(["design", "--graph", "grid:4x4", "--list-symmetries"]) == 0
    out = capsys.readouterr().out
    assert "11 involutive symmetries" in out and out.count(" member(s), ") == 7
    assert main(["design", "--graph", "grid:4x4", "--qp-solver", "daqp", "--symmetry",
                 "g2+reversal", "--json"]) == 0
    res = json.loads(capsys.readouterr().out)
    prob = problem("grid:4x4")
    s = next(c for c in symmetry_classes(prob) if c.name == "g2+reversal")
    assert s.asymmetry(prob.from_matrix(np.array(res["P"]))) < 1e-10
    assert main(["design", "--graph", "grid:4x4", "--symmetry", "nonesuch"]) == 2
    assert "no symmetry class 'nonesuch'" in capsys.readouterr().err


def test_restricted_to_reversal_sqp_finds_the_sdp_optimum_over_reversible_pursuers():
    # Fix(reversal) is the set of pi_p-reversible pursuers, whose optimum the relaxations
    # compute globally by an SDP (a different formulation, solver and code path)
    from meetingtime.relaxations import best_reversible_pursuer

    prob = problem("grid:3x3")  # (the SDP takes minutes at 4 x 4)
    s = next(c for c in symmetry_classes(prob) if c.name == "reversal")
    sdp = best_reversible_pursuer(prob.adjacency, prob.P_e, prob.pi_e, prob.pi_p, method="sdp")
    for seed in (0, 1):
        res = design_pursuer(prob, method="sqp", qp_solver="daqp",
                             x0=prob.random_feasible(seed), tol=1e-8, symmetry=s)
        assert mt.is_reversible(res.P, prob.pi_p, tol=1e-9)
        assert res.objective == pytest.approx(sdp.objective, rel=1e-6)


def test_bench_symmetry_summary_by_hand_and_one_real_job(tmp_path):
    import math

    from meetingtime.bench import symmetry as bs

    def row(mode, sym, i, obj, fixed=""):
        return {"grid": "3x3", "mode": mode, "symmetry": sym, "index": i, "status": "ok",
                "objective": obj, "restricted": math.nan, "kkt": 1e-9, "feasible": True,
                "asymmetry": math.nan if mode == "whole" else 1e-15, "seconds": 1.0 + i,
                "iterations": 5, "fixed_by": fixed, "wall_seconds": 3.0, "error": ""}

    rows = [row("whole", "", 0, 10.0), row("whole", "", 1, 10.5),
            row("start", "g1", 0, 10.000001, "g1:1.0e-09;reversal:1.0e+00"),
            row("start", "g1", 1, 11.0)]
    summ = {(s["mode"], s["symmetry"]): s for s in bs.summarise(rows)}
    # F* = 10.0 (the best row); 10.000001 is within 1e-6 relative, 10.5 is not
    assert summ[("whole", "")]["hits"] == 1 and summ[("start", "g1")]["hits"] == 1
    assert summ[("whole", "")]["median"] == pytest.approx(10.25)
    assert summ[("start", "g1")]["seconds"] == pytest.approx(1.5)
    assert bs.summarise(rows, best={"3x3": 9.0})[0]["hits"] == 0  # a better --best value
    bs.write_report(rows, tmp_path, n_starts=2, workers=1)
    text = (tmp_path / "symmetry.md").read_text()
    assert "| 3x3 | 10.000000 | start g1 | 2 | 1 |" in text
    assert "- 3x3: 10.00000000 (`whole`, start 0): fixed by no class" in text
    back = bs.load_rows(tmp_path / "symmetry.csv")
    assert [r["objective"] for r in back] == [r["objective"] for r in rows]
    # one real job: the restricted search, then the whole problem from its minimum
    out = bs._job(3, "restricted", "g1+reversal", 1)["starts"][0]
    assert out["feasible"] and out["asymmetry"] < 1e-9
    assert out["objective"] <= out["restricted"] * (1 + 1e-12)
    assert "g1+reversal:" in out["fixed_by"]
