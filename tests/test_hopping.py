"""Basin hopping (solvers.hopping) and its benchmark (bench.hopping)."""

from __future__ import annotations

import argparse
import dataclasses
import itertools
import re

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from meetingtime.relaxations import make_evader
from meetingtime.solvers import design_pursuer, sqp
from meetingtime.solvers.hopping import (
    BallPerturbation,
    ChainPerturbation,
    basin_hopping,
    check_inner,
    staged_basin_hopping,
)
from meetingtime.solvers.result import restore_feasibility

import meetingtime as mt
from meetingtime import graphs
from meetingtime.cli import main


def problem(graph, evader="rw"):
    A = graphs.parse_graph(graph)
    ev = make_evader(evader, A)
    return mt.PursuerProblem(A, ev.P, ev.pi, ev.pi)


PROB4 = problem("grid:4x4")


@settings(max_examples=25, deadline=None)
@given(alpha=st.floats(0.01, 1.0), seed=st.integers(0, 2**31 - 2))
def test_perturbation_is_feasible_and_has_every_edge(alpha, seed):
    prob = PROB4
    x = prob.from_matrix(sqp.solve(prob, prob.random_feasible(1), qp_solver="daqp",
                                   tol=1e-6).P)
    xp = ChainPerturbation(prob, alpha, np.random.default_rng(seed))(x.copy())
    P = prob.to_matrix(xp)
    assert np.abs(P.sum(1) - 1).max() < 1e-12
    assert np.abs(prob.pi_p @ P - prob.pi_p).max() < 1e-12
    assert xp.min() > 0  # every edge of the graph positive: any support is reachable
    assert np.all(P[~prob.adjacency] == 0)


@settings(max_examples=25, deadline=None)
@given(alpha=st.floats(0.001, 0.5), radius=st.integers(0, 3), seed=st.integers(0, 2**31 - 2))
def test_ball_move_is_feasible_and_has_every_edge(alpha, radius, seed):
    prob = PROB4
    x = prob.from_matrix(sqp.solve(prob, prob.random_feasible(1), qp_solver="daqp",
                                   tol=1e-6).P)
    move = BallPerturbation(prob, alpha, radius, np.random.default_rng(seed))
    xp = move(x.copy())
    P = prob.to_matrix(xp)
    assert np.abs(P.sum(1) - 1).max() < 1e-12
    assert np.abs(prob.pi_p @ P - prob.pi_p).max() < 1e-12
    assert xp.min() > 0 and np.all(P[~prob.adjacency] == 0)
    # the ball is the centre's neighbourhood in hop distance
    centre = int(np.random.default_rng(seed).integers(prob.n))  # the move's first draw
    d = move.distance[centre]
    assert d[centre] == 0 and np.all(d[prob.adjacency[centre]] <= 1)


def test_ball_move_changes_the_chain_near_its_centre_only():
    # on a long ring a radius-1 ball is 3 nodes of 24: most rows keep ~(1 - α) of their flow
    prob = problem("ring:24")
    x = prob.random_feasible(3)
    move = BallPerturbation(prob, 1e-6, 1, np.random.default_rng(5))
    xp = move(x.copy())
    centre = int(np.random.default_rng(5).integers(prob.n))
    P, P0 = prob.to_matrix(xp), prob.to_matrix(x)
    change = np.abs(P - P0).sum(1)
    near = move.distance[centre] <= 2
    assert change[near].max() > 1e-2  # the ball was redrawn
    # far from it only the rescaling that restores the column sums acts: small
    assert change[~near].max() < 0.5 * change[near].max()


def test_partial_ball_redraw_mixes_the_chain_with_the_full_redraw():
    # beta = 1 is the full redraw with the same draws; beta < 1 keeps (1 - beta) of each
    # flow in the ball, so the rows there move by about beta of the full redraw's change
    prob = problem("ring:24")
    x = prob.random_feasible(3)
    full = BallPerturbation(prob, 1e-6, 1, np.random.default_rng(5))(x.copy())
    same = BallPerturbation(prob, 1e-6, 1, np.random.default_rng(5), inner=1.0)(x.copy())
    assert np.array_equal(full, same)
    move = BallPerturbation(prob, 1e-6, 1, np.random.default_rng(5), inner=0.25)
    part = move(x.copy())
    P, P0, Pf = (prob.to_matrix(v) for v in (part, x, full))
    assert np.abs(P.sum(1) - 1).max() < 1e-12 and np.abs(prob.pi_p @ P - prob.pi_p).max() < 1e-12
    ball = move.distance[move.last[0]] <= 1
    change, change_full = np.abs(P - P0).sum(1)[ball], np.abs(Pf - P0).sum(1)[ball]
    assert 0 < change.sum() < 0.5 * change_full.sum()
    for bad in (0, -0.1, 1.5, float("nan"), True, "x"):
        with pytest.raises(mt.InvalidOptionError, match="inner weight"):
            BallPerturbation(prob, 0.02, 1, np.random.default_rng(0), inner=bad)


def test_alpha_one_is_random_restarts_with_the_same_seeds():
    prob = problem("grid:4x4")
    runs = []

    def local(x, limit):
        runs.append(x.copy())
        return sqp.solve(prob, x, qp_solver="daqp", tol=1e-8, time_limit=limit)

    res = basin_hopping(prob, local, prob.random_feasible(0), hops=3, alpha=1.0, seed=7)
    # the same random chains, drawn from the same generator
    rng = np.random.default_rng(7)
    for x in runs[1:]:
        expect = restore_feasibility(prob, prob.random_feasible(int(rng.integers(2**31 - 1))))
        assert np.allclose(x, expect, atol=1e-12)
    hist = res.extras["hopping"]["history"]
    assert len(hist) == 4 and res.extras["hopping"]["hops"] == 3
    # the result is the best verified local minimum of the four, and "best" never rises
    objs = [h["objective"] for h in hist]
    assert res.objective == pytest.approx(min(objs), rel=1e-12)
    bests = [h["best"] for h in hist]
    assert all(b1 >= b2 for b1, b2 in itertools.pairwise(bests))
    assert all(h["accepted"] == (i == 0 or h["objective"] < bests[i - 1] * (1 - 1e-9))
               for i, h in enumerate(hist))


def test_unconverged_or_infeasible_local_results_are_never_kept():
    prob = problem("grid:3x3")
    calls = []

    def local(x, limit):
        res = sqp.solve(prob, x, qp_solver="daqp", tol=1e-8)
        calls.append(res)
        if len(calls) == 2:  # a lower objective that does not claim convergence
            return dataclasses.replace(res, objective=res.objective - 1.0, success=False,
                                       status="max_iter")
        if len(calls) == 3:  # a lower objective from a chain that fails verification
            ver = dataclasses.replace(res.verification, feasible=False)
            return dataclasses.replace(res, objective=res.objective - 2.0, verification=ver)
        return res

    res = basin_hopping(prob, local, prob.random_feasible(0), hops=3, alpha=0.5, seed=0)
    assert len(calls) == 4
    assert res.success and res.verification.feasible
    assert res.objective == pytest.approx(min(calls[0].objective, calls[3].objective))
    hist = res.extras["hopping"]["history"]
    assert hist[1]["accepted"] is False and hist[2]["accepted"] is False


def test_patience_and_time_limit_end_the_hopping():
    prob = problem("grid:3x3")  # one minimum: no hop improves on it

    def local(x, limit):
        return sqp.solve(prob, x, qp_solver="daqp", tol=1e-8, time_limit=limit)

    res = basin_hopping(prob, local, prob.random_feasible(0), hops=50, alpha=0.8,
                        patience=3, seed=0)
    assert res.extras["hopping"]["hops"] == 3
    res = basin_hopping(prob, local, prob.random_feasible(0), hops=10**6, alpha=0.8,
                        seed=0, time_limit=0.5)
    assert 0.5 <= res.extras["hopping"]["seconds"] < 5.0
    assert res.success


def test_hopping_finds_a_lower_minimum_than_its_start_on_6x6():
    prob = problem("grid:6x6")
    one = design_pursuer(prob, method="sqp", qp_solver="daqp")
    hop = design_pursuer(problem("grid:6x6"), method="sqp", qp_solver="daqp", hops=40,
                         hop_alpha=1.0, seed=0)
    # from the max-entropy start SQP stops at 40.636; random restarts reach 40.362
    # (bench/results/basins.md: 2 of 20)
    assert one.objective > 40.6
    assert hop.objective < one.objective - 0.1
    assert hop.extras["starts"][0]["hops"] >= 1 and hop.verification.feasible


def test_staged_hopping_continues_from_the_best_of_each_stage():
    """Stages (1, 0.3) on 6 x 6: stage 1 starts from stage 0's best minimum (its first
    local solve returns that minimum), the record's ``best`` never increases, the result
    is the lowest verified minimum of all the solves, and the hops are shared out."""
    prob = problem("grid:6x6")
    calls, results = [], []

    def local(x, limit):
        calls.append(x.copy())
        results.append(sqp.solve(prob, x, qp_solver="daqp", tol=1e-8, time_limit=limit))
        return results[-1]

    res = staged_basin_hopping(prob, local, prob.random_feasible(5), hops=7, alpha=(1.0, 0.3),
                               seed=3)
    hop = res.extras["hopping"]
    hist = hop["history"]
    stages = [h["stage"] for h in hist]
    assert stages == [0] * 4 + [1] * 5  # 7 // 2 = 3 hops, then the other 4
    assert hop["hops"] == 7 and hop["alpha"] == [1.0, 0.3]
    stage0_best = min(results[:4], key=lambda r: r.objective)
    assert np.array_equal(calls[4], prob.from_matrix(stage0_best.P))
    assert hist[4]["objective"] == pytest.approx(stage0_best.objective, rel=1e-9)
    bests = [h["best"] for h in hist]
    assert all(b2 <= b1 for b1, b2 in itertools.pairwise(bests))
    assert all(t2 >= t1 for t1, t2 in itertools.pairwise(h["seconds"] for h in hist))
    assert res.objective == pytest.approx(min(h["objective"] for h in hist), rel=1e-12)
    assert res.verification.feasible
    # one weight is plain basin hopping, seed for seed
    one = staged_basin_hopping(prob, local, prob.random_feasible(5), hops=2, alpha=(0.8,),
                               seed=3)
    ref = basin_hopping(prob, local, prob.random_feasible(5), hops=2, alpha=0.8, seed=3)
    assert [h["objective"] for h in one.extras["hopping"]["history"]] == pytest.approx(
        [h["objective"] for h in ref.extras["hopping"]["history"]], rel=1e-12)


def test_intensification_polishes_each_new_best_and_keeps_the_outer_stream():
    """A scripted landscape: the outer solves give 10, 12, 8 and each new best (10, 8)
    is searched around by inner hops (patience 2) that give 9, 9.5, 9.2 and 8.5, 8.1.
    The records are in the order solved, inner ones flagged, with the right ``accepted``
    and ``best``; the result is the lowest (8); the outer restarts are the very chains of
    the run without intensification, and the inner hops are ``α``-moves of the inner
    incumbent with seeds from their own stream."""
    prob = PROB4
    base = sqp.solve(prob, prob.random_feasible(0), qp_solver="daqp", tol=1e-8)
    script = iter([10.0, 9.0, 9.5, 9.2, 12.0, 8.0, 8.5, 8.1])
    calls = []

    def local(x, limit):
        calls.append(x.copy())
        return dataclasses.replace(base, objective=next(script))

    res = basin_hopping(prob, local, prob.random_feasible(1), hops=2, alpha=1.0, seed=4,
                        intensify=(0.3, 2))
    hist = res.extras["hopping"]["history"]
    assert len(calls) == len(hist) == 8 and res.extras["hopping"]["hops"] == 7
    assert [h["objective"] for h in hist] == [10.0, 9.0, 9.5, 9.2, 12.0, 8.0, 8.5, 8.1]
    assert [bool(h.get("inner")) for h in hist] == [0, 1, 1, 1, 0, 0, 1, 1]
    assert [h["accepted"] for h in hist] == [True, True, False, False, False, True, False,
                                             False]
    assert [h["best"] for h in hist] == [10.0, 9.0, 9.0, 9.0, 9.0, 8.0, 8.0, 8.0]
    assert res.objective == 8.0 and res.extras["hopping"]["accepted"] == 2
    assert all(t2 >= t1 for t1, t2 in itertools.pairwise(h["seconds"] for h in hist))
    # the outer moves: restarts drawn from default_rng(seed), as without intensification
    outer = np.random.default_rng(4)
    for i in (4, 5):
        expect = restore_feasibility(prob, prob.random_feasible(int(outer.integers(2**31 - 1))))
        assert np.allclose(calls[i], expect, atol=1e-12)
    # the first inner move: (1 - α) x* + α x_rand, seeds from SeedSequence(seed).spawn(2)[1]
    inner_seed = int(np.random.default_rng(np.random.SeedSequence(4).spawn(2)[1])
                     .integers(2**63 - 1))
    draw = int(np.random.default_rng(inner_seed).integers(2**31 - 1))
    x_star = prob.from_matrix(base.P)
    expect = restore_feasibility(prob, 0.7 * x_star + 0.3 * prob.random_feasible(draw))
    assert np.allclose(calls[1], expect, atol=1e-12)


def test_intensification_by_ball_hops_moves_like_the_ball_perturbation():
    """``intensify=(α, p, r)``: the inner hops are ball moves of radius ``r`` (weight α
    elsewhere) with the inner stream's seed; the outer restarts are unchanged."""
    prob = PROB4
    base = sqp.solve(prob, prob.random_feasible(0), qp_solver="daqp", tol=1e-8)
    script = iter([10.0, 11.0, 12.0, 13.0])
    calls = []

    def local(x, limit):
        calls.append(x.copy())
        return dataclasses.replace(base, objective=next(script))

    res = basin_hopping(prob, local, prob.random_feasible(1), hops=1, alpha=1.0, seed=4,
                        intensify=(0.02, 2, 1))
    hist = res.extras["hopping"]["history"]
    assert [bool(h.get("inner")) for h in hist] == [0, 1, 1, 0]
    assert res.objective == 10.0
    inner_seed = int(np.random.default_rng(np.random.SeedSequence(4).spawn(2)[1])
                     .integers(2**63 - 1))
    move = BallPerturbation(prob, 0.02, 1, np.random.default_rng(inner_seed))
    assert np.allclose(calls[1], move(prob.from_matrix(base.P)), atol=1e-12)
    outer = np.random.default_rng(4)
    expect = restore_feasibility(prob, prob.random_feasible(int(outer.integers(2**31 - 1))))
    assert np.allclose(calls[3], expect, atol=1e-12)
    # a whole-chain polish draws another first move from the same seed
    whole = restore_feasibility(prob, 0.98 * prob.from_matrix(base.P) + 0.02 * prob.random_feasible(
        int(np.random.default_rng(inner_seed).integers(2**31 - 1))))
    assert not np.allclose(calls[1], whole, atol=1e-6)


def test_hopping_with_an_inner_weight_makes_partial_ball_redraws():
    """``inner=β``: the outer hops and a ball polish's are the moves of
    ``BallPerturbation(..., inner=β)`` with their seeds; without a ball it is an error."""
    prob = PROB4
    base = sqp.solve(prob, prob.random_feasible(0), qp_solver="daqp", tol=1e-8)
    for intensify, k in ((None, 1), ((0.02, 1, 1), 1)):
        script = iter([10.0, 11.0, 12.0, 13.0])
        calls = []

        def local(x, limit, calls=calls, script=script):
            calls.append(x.copy())
            return dataclasses.replace(base, objective=next(script))

        basin_hopping(prob, local, prob.random_feasible(1), hops=1, alpha=0.02, seed=4,
                      radius=1, inner=0.4, intensify=intensify)
        seed = 4 if intensify is None else int(np.random.default_rng(
            np.random.SeedSequence(4).spawn(2)[1]).integers(2**63 - 1))
        want = BallPerturbation(prob, 0.02, 1, np.random.default_rng(seed), inner=0.4)(
            prob.from_matrix(base.P))
        full = BallPerturbation(prob, 0.02, 1, np.random.default_rng(seed))(
            prob.from_matrix(base.P))
        assert np.allclose(calls[k], want, atol=1e-12)
        assert not np.allclose(calls[k], full, atol=1e-6)
    with pytest.raises(mt.InvalidOptionError, match="needs a hop radius"):
        basin_hopping(prob, lambda x, limit: base, prob.random_feasible(1), hops=1,
                      alpha=0.02, inner=0.4)
    with pytest.raises(mt.InvalidOptionError, match="needs a hop radius"):
        design_pursuer(prob, method="sqp", qp_solver="daqp", hops=1, hop_inner=0.4)
    # a ball polish is a ball to redraw: allowed without an outer radius
    assert check_inner(0.4, None, (0.02, 2, 1)) == 0.4
    assert check_inner(0.4, None, ((0.5, 2), (0.02, 2, 1))) == 0.4
    with pytest.raises(mt.InvalidOptionError, match="inner weight"):
        design_pursuer(prob, method="sqp", qp_solver="daqp", hops=1, hop_radius=1,
                       hop_inner=0.0)
    res = design_pursuer(prob, method="sqp", qp_solver="daqp", hops=2, hop_radius=1,
                         hop_alpha=0.02, hop_inner=0.5, seed=1)
    assert res.verification.feasible and res.extras["hopping"]["hops"] == 2
    assert res.extras["hopping"]["inner"] == 0.5  # (the result says which move it made)


def test_cli_hop_inner_reaches_design_pursuer(capsys):
    import json

    assert main(["design", "--graph", "grid:3x3", "--qp-solver", "daqp", "--hops", "2",
                 "--hop-alpha", "0.05", "--hop-radius", "1", "--hop-inner", "0.5",
                 "--json"]) == 0
    assert json.loads(capsys.readouterr().out)["hopping"]["hops"] == 2
    for bad in ("0", "1.5", "x"):
        with pytest.raises(SystemExit):
            main(["design", "--graph", "grid:3x3", "--hops", "2", "--hop-inner", bad,
                  "--hop-radius", "1"])
        assert "--hop-inner" in capsys.readouterr().err
    assert main(["design", "--graph", "grid:3x3", "--hops", "2", "--hop-inner", "0.5"]) == 2
    assert "radius" in capsys.readouterr().err


def test_polishes_in_turn_return_to_the_first_after_an_improvement():
    """``intensify=((0.02, 1, 1), (0.3, 1))``: the ball polish fails (11), the whole-chain
    polish improves (9, then fails with 9.5), so the ball polish runs again (12) and then
    the whole-chain one (13): both fail in turn, done.  The moves are the ball move and
    the whole-chain move of the incumbent, each polish run with the next inner seed."""
    prob = PROB4
    base = sqp.solve(prob, prob.random_feasible(0), qp_solver="daqp", tol=1e-8)
    script = iter([10.0, 11.0, 9.0, 9.5, 12.0, 13.0])
    calls = []

    def local(x, limit):
        calls.append(x.copy())
        return dataclasses.replace(base, objective=next(script))

    res = basin_hopping(prob, local, prob.random_feasible(1), hops=0, alpha=1.0, seed=4,
                        intensify=((0.02, 1, 1), (0.3, 1)))
    hist = res.extras["hopping"]["history"]
    assert [h["objective"] for h in hist] == [10.0, 11.0, 9.0, 9.5, 12.0, 13.0]
    assert [h.get("polish") for h in hist] == [None, 0, 1, 1, 0, 1]
    assert [bool(h.get("inner")) for h in hist] == [0, 1, 1, 1, 1, 1]
    assert res.objective == 9.0 and len(calls) == 6
    stream = np.random.default_rng(np.random.SeedSequence(4).spawn(2)[1])
    seeds = [int(stream.integers(2**63 - 1)) for _ in range(4)]
    x_star = prob.from_matrix(base.P)
    ball = BallPerturbation(prob, 0.02, 1, np.random.default_rng(seeds[0]))
    assert np.allclose(calls[1], ball(x_star), atol=1e-12)
    whole = ChainPerturbation(prob, 0.3, np.random.default_rng(seeds[1]))
    assert np.allclose(calls[2], whole(x_star), atol=1e-12)
    ball = BallPerturbation(prob, 0.02, 1, np.random.default_rng(seeds[2]))
    assert np.allclose(calls[4], ball(x_star), atol=1e-12)
    # a single polish, or a one-element sequence, is the run of before (no ``polish`` key)
    for intensify in ((0.02, 1, 1), [(0.02, 1, 1)]):
        script = iter([10.0, 11.0])
        one = basin_hopping(prob, local, prob.random_feasible(1), hops=0, alpha=1.0, seed=4,
                            intensify=intensify)
        assert [h.get("polish") for h in one.extras["hopping"]["history"]] == [None, None]


def test_a_polish_gap_polishes_near_minima_once_and_records_the_runs_best():
    """``polish_gap=0.1``, ``intensify=(0.3, 1)``: the first minimum (10) is polished (10.5
    fails); a restart at 10.5 (met in that polish) and one at 10.0 (the incumbent's
    minimum) are not; one at 10.8 (within 10 %) is, and its polish finds 9.0, a new best of
    the run; 12.0 is beyond the gap of 9.0.  ``accepted`` marks the run's new bests only,
    ``best`` is the run's best."""
    prob = PROB4
    base = sqp.solve(prob, prob.random_feasible(0), qp_solver="daqp", tol=1e-8)
    values = [10.0, 10.5, 10.5, 10.0, 10.8, 9.0, 9.3, 12.0]
    script = iter(values)

    def local(x, limit):
        return dataclasses.replace(base, objective=next(script))

    res = basin_hopping(prob, local, prob.random_feasible(1), hops=4, alpha=1.0, seed=4,
                        intensify=(0.3, 1), polish_gap=0.1)
    hist = res.extras["hopping"]["history"]
    assert [h["objective"] for h in hist] == values
    assert [bool(h.get("inner")) for h in hist] == [0, 1, 0, 0, 0, 1, 1, 0]
    assert [h["accepted"] for h in hist] == [True, False, False, False, False, True, False,
                                             False]
    assert [h["best"] for h in hist] == [10.0] * 5 + [9.0] * 3
    assert res.objective == 9.0 and res.extras["hopping"]["accepted"] == 1  # (after the first)
    # without the gap only the new bests are polished: 10.8 is a plain restart
    script = iter([10.0, 10.5, 10.5, 10.0, 10.8, 12.0])
    plain = basin_hopping(prob, local, prob.random_feasible(1), hops=4, alpha=1.0, seed=4,
                          intensify=(0.3, 1))
    assert [bool(h.get("inner")) for h in plain.extras["hopping"]["history"]] == \
        [0, 1, 0, 0, 0, 0]
    assert plain.objective == 10.0


@pytest.mark.parametrize("gap", [-0.1, float("nan"), float("inf"), "x"])
def test_a_bad_polish_gap_raises(gap):
    with pytest.raises(mt.InvalidOptionError, match="polish gap"):
        design_pursuer(PROB4, method="sqp", qp_solver="daqp", hops=1,
                       hop_intensify=(0.5, 2), hop_polish_gap=gap)
    with pytest.raises(SystemExit):
        main(["design", "--graph", "grid:2x2", "--hop-polish-gap", str(gap)])


def test_polishes_in_turn_through_design_pursuer_the_cli_and_the_bench(capsys, tmp_path):
    import json

    from meetingtime.bench.hopping import _intensify_cell, _plan, load_rows, summarise, write_report
    from meetingtime.solvers.cli import _intensify
    from meetingtime.solvers.hopping import check_intensify, parse_intensify, polishes_of

    one = design_pursuer(problem("grid:3x3"), method="sqp", qp_solver="daqp",
                         hop_intensify=[(0.5, 2, 1), (0.5, 1)])
    # 3 x 3 has one minimum: 2 failed ball hops, 1 failed whole-chain hop
    assert [h.get("polish") for h in one.extras["hopping"]["history"]] == [None, 0, 0, 1]
    assert check_intensify([(0.5, 2, 1), [0.5, 1]]) == ((0.5, 2, 1), (0.5, 1, None))
    assert polishes_of((0.5, 2)) == ((0.5, 2, None),) and polishes_of(None) == ()
    assert _intensify("0.02,15,4+0.5,15") == ((0.02, 15, 4), (0.5, 15, None))
    assert parse_intensify("0.02/15/4+0.5/15", sep="/") == _intensify("0.02,15,4+0.5,15")
    for bad in ("0.5/2/1/1", "0.5", "0.5/x", "0.5/2+"):
        with pytest.raises(ValueError):
            parse_intensify(bad, sep="/")
    assert main(["design", "--graph", "grid:3x3", "--qp-solver", "daqp",
                 "--hop-intensify", "0.5,1,1+0.5,1", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert [h.get("polish") for h in out["hopping"]["history"]] == [None, 0, 1]
    for bad in ("0.5,2+", "0.5,2+0.5", "0.5,2+1.5,2", "0.5,2+0.5,2,-1"):
        with pytest.raises(SystemExit):
            main(["design", "--graph", "grid:3x3", "--hop-intensify", bad])
        assert "--hop-intensify" in capsys.readouterr().err
    for bad in ((), [()], [(0.5, 2), 0.5], [(0.5, 2), (0.5, 0)], [(0.5, 2), (0.5, 2, -1)]):
        with pytest.raises(mt.InvalidOptionError):
            design_pursuer(problem("grid:3x3"), method="sqp", qp_solver="daqp",
                           hop_intensify=bad)
    # the bench: plan syntax, label, CSV cell and round trip
    plan = _plan("sqp/daqp:1+0.02/15/4+0.5/15")
    assert plan == (("sqp", "daqp", 1.0, None, ((0.02, 15, 4), (0.5, 15, None)), 0.0, None,
                     1, False, 0.0),)
    row = {"grid": "g", "method": "sqp", "qp_solver": "daqp", "alpha": 1.0, "index": 0,
           "status": "ok", "feasible": True, "objective": 10.0, "seconds": 10.0, "hops": 3,
           "radius": None, "intensify": plan[0][4], "trajectory": "2.0:10.0"}
    _, summ = summarise([row])
    assert summ[0]["intensify"] == ((0.02, 15, 4), (0.5, 15, None)) and summ[0]["hits"] == 1
    write_report([row], tmp_path, n_runs=1, workers=1)
    assert ("| g | 10.000000 | sqp (daqp) restarts, each new best polished by ball hopping "
            "r=4 α=0.02 (patience 15), then hopping α=0.5 (patience 15), in turn | 1 |"
            ) in (tmp_path / "hopping.md").read_text()
    back = load_rows(tmp_path / "hopping.csv")  # (the tuple, written out)
    assert back[0]["intensify"] == ((0.02, 15, 4), (0.5, 15, None))
    write_report([{**row, "intensify": _intensify_cell(plan[0][4])}], tmp_path, n_runs=1,
                 workers=1)  # (the cell, as run_hopping writes it)
    assert ",0.02/15/4+0.5/15," in (tmp_path / "hopping.csv").read_text()
    back = load_rows(tmp_path / "hopping.csv")
    assert back[0]["intensify"] == ((0.02, 15, 4), (0.5, 15, None))
    assert back[0]["polish_gap"] == 0.0  # (no gap: an empty cell)


def test_a_polish_gap_in_the_bench_plan_label_and_csv(tmp_path):
    from meetingtime.bench.hopping import _plan, load_rows, summarise, write_report

    plan = _plan("sqp/daqp:1+0.5/15~0.01,sqp/daqp:1+0.5/15")
    assert [c[5] for c in plan] == [0.01, 0.0]
    for bad in ("sqp/daqp:1~0.01", "sqp/daqp:1+0.5/15~-1", "sqp/daqp:1+0.5/15~x"):
        with pytest.raises(argparse.ArgumentTypeError):
            _plan(bad)
    row = {"grid": "g", "method": "sqp", "qp_solver": "daqp", "alpha": 1.0, "index": 0,
           "status": "ok", "feasible": True, "objective": 10.0, "seconds": 10.0, "hops": 3,
           "radius": None, "intensify": (0.5, 15, None), "trajectory": "2.0:10.0"}
    rows = [{**row, "polish_gap": 0.01}, {**row, "trajectory": "4.0:10.0"}]
    _, summ = summarise(rows)  # two configurations, told apart by the gap
    assert [(s["polish_gap"], s["ert_seconds"]) for s in summ] == [(0.01, 2.0), (0.0, 4.0)]
    write_report(rows, tmp_path, n_runs=1, workers=1)
    text = (tmp_path / "hopping.md").read_text()
    assert ("sqp (daqp) restarts, each new best and each minimum within 1 % of it (once) "
            "polished by hopping α=0.5 (patience 15) | 1 |") in text
    assert [r["polish_gap"] for r in load_rows(tmp_path / "hopping.csv")] == [0.01, 0.0]


def test_intensified_restarts_on_6x6_through_design_pursuer_and_the_cli(capsys):
    import json

    prob = problem("grid:6x6")
    res = design_pursuer(prob, method="sqp", qp_solver="daqp", hops=4, hop_alpha=1.0,
                         hop_intensify=(0.5, 3), seed=0)
    hist = res.extras["hopping"]["history"]
    assert any(h.get("inner") for h in hist)  # the first minimum is a new best: polished
    assert res.objective == pytest.approx(min(h["objective"] for h in hist), rel=1e-12)
    assert res.verification.feasible and res.success
    assert main(["design", "--graph", "grid:3x3", "--qp-solver", "daqp", "--hops", "1",
                 "--hop-alpha", "1", "--hop-intensify", "0.5,2", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    # 3 x 3 has one minimum: the first solve, 2 failed inner hops, one restart
    assert [bool(h.get("inner")) for h in out["hopping"]["history"]] == [0, 1, 1, 0]
    # hops=0: no restarts, but the start's minimum is still polished (not silently ignored)
    one = design_pursuer(problem("grid:3x3"), method="sqp", qp_solver="daqp",
                         hop_intensify=(0.5, 2))
    assert [bool(h.get("inner")) for h in one.extras["hopping"]["history"]] == [0, 1, 1]
    from meetingtime.solvers.cli import _intensify

    assert _intensify("0.02,15,4") == (0.02, 15, 4) and _intensify("0.5,15") == (0.5, 15, None)
    for bad in ("0.5", "0,3", "0.5,0", "0.5,x", "1.5,2", "0.5,2,-1", "0.5,2,1,1"):
        with pytest.raises(SystemExit):
            main(["design", "--graph", "grid:3x3", "--hop-intensify", bad])
        assert "--hop-intensify" in capsys.readouterr().err


def test_bad_hopping_options_are_clear_errors():
    prob = problem("grid:3x3")
    for kw in ({"hop_alpha": 0.0}, {"hop_alpha": 1.5}, {"hops": -1},
               {"hops": 2, "hop_patience": 0}, {"hops": 2, "hop_radius": -1},
               {"hops": 2, "hop_radius": 1.5}, {"hop_alpha": (1.0, 0.0)},
               {"hop_alpha": ()}, {"hop_alpha": "x"}, {"hop_intensify": (0.0, 3)},
               {"hop_intensify": (0.5, 0)}, {"hop_intensify": (0.5, 1.5)},
               {"hop_intensify": 0.5}, {"hop_intensify": (0.5, True)},
               {"hop_intensify": (0.5, 3, -1)}, {"hop_intensify": (0.5, 3, 1.5)},
               {"hop_intensify": (0.5, 3, True)}, {"hop_intensify": (0.5, 3, 2, 2)}):
        with pytest.raises(mt.InvalidOptionError):
            design_pursuer(prob, method="sqp", qp_solver="daqp", **{"hops": 1, **kw})
    assert issubclass(mt.InvalidOptionError, ValueError)


def test_cli_design_with_hops(capsys):
    import json

    assert main(["design", "--graph", "grid:3x3", "--qp-solver", "daqp", "--hops", "2"]) == 0
    assert "2 hop(s)" in capsys.readouterr().out
    assert main(["design", "--graph", "grid:3x3", "--qp-solver", "daqp", "--hops", "2",
                 "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["hopping"]["hops"] == 2 and len(out["hopping"]["history"]) == 3
    assert main(["design", "--graph", "grid:3x3", "--qp-solver", "daqp", "--hops", "2",
                 "--hop-alpha", "1,0.3", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["hopping"]["alpha"] == [1.0, 0.3]
    assert [h["stage"] for h in out["hopping"]["history"]] == [0, 0, 1, 1]


def test_hit_times_and_ert_by_hand(tmp_path):
    from meetingtime.bench.hopping import hit_time, summarise, write_report

    def row(method, alpha, i, traj, sec, status="ok", feasible=True):
        return {"grid": "g", "method": method, "qp_solver": "", "alpha": alpha, "index": i,
                "status": status, "feasible": feasible,
                "objective": traj[-1][1] if traj else np.nan, "seconds": sec,
                "hops": len(traj), "trajectory": ";".join(f"{t}:{f}" for t, f in traj)}

    rows = [row("sqp", 0.8, 0, [(1.0, 12.0), (4.0, 10.0)], 10.0),
            row("sqp", 0.8, 1, [(1.0, 11.0), (3.0, 10.05)], 10.0),
            row("slsqp", 0.8, 0, [(2.0, 10.0)], 10.0),
            row("slsqp", 0.8, 1, [(1.0, 9.0)], 10.0, feasible=False)]  # neither F* nor a hit
    assert hit_time(rows[0], 10.0) == 4.0 and hit_time(rows[1], 10.0) == np.inf
    assert hit_time(rows[3], 100.0) == np.inf
    fstar, summ = summarise(rows)
    assert fstar == {"g": 10.0}
    by = {s["method"]: s for s in summ}
    # sqp: hit at 4 s, the other run used all 10 s -> 14 / 1; within 1 %: 4 + 3 over 2
    assert by["sqp"]["hits"] == 1 and by["sqp"]["ert_seconds"] == pytest.approx(14.0)
    assert by["sqp"]["hits_loose"] == 2 and by["sqp"]["ert_loose_seconds"] == pytest.approx(3.5)
    assert by["slsqp"]["hits"] == 1 and by["slsqp"]["ert_seconds"] == pytest.approx(12.0)
    # within 0.1 %: 10.05 is 0.5 % off, so still one hit
    assert by["sqp"]["hits_mid"] == 1 and by["sqp"]["ert_mid_seconds"] == pytest.approx(14.0)
    _, summ2 = summarise(rows, best={"g": 9.5})
    assert all(s["hits"] == 0 and s["ert_seconds"] == np.inf for s in summ2)
    write_report(rows, tmp_path, n_runs=2, workers=1)
    text = (tmp_path / "hopping.md").read_text()
    assert "| g | 10.000000 | sqp hopping α=0.8 | 2 |" in text
    assert "- g, hopping α=0.8: to F*: 0.9x (14.0 s vs 12.0 s)" in text
    # the ball move at the same α is another configuration (CSV: radius cell empty = None)
    ball = [{**row("sqp", 0.8, 0, [(5.0, 10.0)], 10.0), "radius": 2},
            {**row("slsqp", 0.8, 0, [(1.0, 10.5)], 10.0), "radius": "2"}]
    _, summ3 = summarise(rows + ball)
    assert len(summ3) == 4
    b = next(s for s in summ3 if s["radius"] == 2 and s["method"] == "sqp")
    assert b["runs"] == 1 and b["ert_seconds"] == pytest.approx(5.0)
    write_report(rows + ball, tmp_path, n_runs=2, workers=1)
    text = (tmp_path / "hopping.md").read_text()
    assert "| g | 10.000000 | sqp ball hopping r=2 α=0.8 | 1 |" in text
    assert "- g, ball hopping r=2 α=0.8: to F*: only SQP reached it" in text
    from meetingtime.bench.hopping import load_rows

    back = load_rows(tmp_path / "hopping.csv")
    assert sorted(str(r["radius"]) for r in back) == ["2", "2", "None", "None", "None", "None"]


def test_the_same_minimum_again_is_not_an_improvement():
    prob = problem("grid:3x3")
    base = sqp.solve(prob, prob.random_feasible(0), qp_solver="daqp", tol=1e-8)
    k = [0]

    def local(x, limit):  # every hop "lower" by rounding only (1e-13 relative)
        k[0] += 1
        return dataclasses.replace(base, objective=base.objective * (1 - 1e-13 * k[0]))

    res = basin_hopping(prob, local, prob.random_feasible(0), hops=20, patience=2, seed=0)
    assert res.extras["hopping"]["hops"] == 2 and res.extras["hopping"]["accepted"] == 0


def test_staged_configuration_in_the_report_and_its_csv(tmp_path):
    """A staged configuration (``alpha = (1, 0.3)``) is a configuration of its own: it is
    labelled, summarised apart from plain restarts, and read back from the CSV."""
    from meetingtime.bench.hopping import _plan, load_rows, summarise, write_report

    def row(alpha, i, traj):
        return {"grid": "g", "method": "sqp", "qp_solver": "daqp", "alpha": alpha,
                "index": i, "status": "ok", "feasible": True, "objective": traj[-1][1],
                "seconds": 10.0, "hops": 3, "radius": None,
                "trajectory": ";".join(f"{t}:{f}" for t, f in traj)}

    rows = [row(1.0, 0, [(1.0, 11.0)]), row((1.0, 0.3), 0, [(1.0, 11.0), (6.0, 10.0)]),
            {**row(1.0, 0, [(2.0, 10.0)]), "intensify": (0.5, 15)},
            {**row(1.0, 0, [(3.0, 10.0)]), "intensify": (0.02, 15, 4)}]
    _, summ = summarise(rows)
    assert [(s["alpha"], s["intensify"], s["hits"]) for s in summ] == [
        (1.0, None, 0), ((1.0, 0.3), None, 1), (1.0, (0.5, 15, None), 1),
        (1.0, (0.02, 15, 4), 1)]
    write_report(rows, tmp_path, n_runs=1, workers=1)
    text = (tmp_path / "hopping.md").read_text()
    assert "| g | 10.000000 | sqp (daqp) restarts, then hopping α=0.3 | 1 |" in text
    assert ("| g | 10.000000 | sqp (daqp) restarts, each new best polished by hopping α=0.5 "
            "(patience 15) | 1 |") in text
    assert ("| g | 10.000000 | sqp (daqp) restarts, each new best polished by ball hopping "
            "r=4 α=0.02 (patience 15) | 1 |") in text
    back = load_rows(tmp_path / "hopping.csv")
    assert [(r["alpha"], r["intensify"]) for r in back] == [
        (1.0, None), ((1.0, 0.3), None), (1.0, (0.5, 15, None)), (1.0, (0.02, 15, 4))]
    assert _plan("sqp/daqp:1,sqp/daqp:1|0.3,sqp/daqp:1+0.5/15,sqp/daqp:1+0.02/15/4,"
                 "slsqp:0.02:2") == (
        ("sqp", "daqp", 1.0, None, None, 0.0, None, 1, False, 0.0),
        ("sqp", "daqp", (1.0, 0.3), None, None, 0.0, None, 1, False, 0.0),
        ("sqp", "daqp", 1.0, None, (0.5, 15, None), 0.0, None, 1, False, 0.0),
        ("sqp", "daqp", 1.0, None, (0.02, 15, 4), 0.0, None, 1, False, 0.0),
        ("slsqp", "", 0.02, 2, None, 0.0, None, 1, False, 0.0))


@pytest.mark.parametrize("text", ["sqp", "sqp/daqp:0", "sqp/daqp:1|1.5", "sqp:x",
                                  ":1", "sqp:1:-1", "", "sqp:1+", "sqp:1+0.5",
                                  "sqp:1+1.5/3", "sqp:1+0.5/0", "sqp:1+0.5/3/-1",
                                  "sqp:1+0.5/3/1.5", "sqp:1+0.5/3/2/2", "sqp:1!",
                                  "sqp:1!0.01", "sqp:1!-1/1e-3", "sqp:1!0.01/0",
                                  "sqp:1!a/b", "sqp/daqp*0:1", "sqp/daqp*x:1", "sqp*:1"])
def test_bench_hopping_rejects_a_bad_plan_with_a_usage_error(text, capsys):
    with pytest.raises(SystemExit) as exc:
        main(["bench", "hopping", "--plan", text, "--from-csv", "none.csv"])
    assert exc.value.code == 2
    assert "--plan" in capsys.readouterr().err


def test_sqp_cutoff_stops_at_the_first_iterate_below_the_residual_level():
    """``cutoff=(F_max, κ)`` stops SQP (status ``cutoff``, not a success) at the first
    iterate whose KKT residual is ``<= κ`` while its objective is above ``F_max``; the run
    up to there is the uncut run's (same iterates), and ``F_max = inf`` never cuts."""
    prob = problem("grid:5x5")
    x0 = prob.random_feasible(3)
    seen: list[float] = []
    full = sqp.solve(prob, x0, qp_solver="daqp", tol=1e-8,
                     callback=lambda x, f: seen.append(f))
    kkts = [h["kkt"] for h in full.history if "accepted" in h]
    kappa = 1e-2
    # the first iterate (after a step) whose residual is <= κ: step j's record holds the
    # residual of the iterate after step j - 1
    j = next(i for i in range(1, len(kkts)) if kkts[i] <= kappa)
    F_max = full.objective * (1 - 1e-3)  # below the minimum: the first such iterate is cut
    cut = sqp.solve(prob, x0, qp_solver="daqp", tol=1e-8, cutoff=(F_max, kappa))
    assert cut.status == "cutoff" and not cut.success
    assert cut.iterations == j + 1 < full.iterations
    assert cut.claimed_objective == pytest.approx(seen[j - 1], rel=1e-12)
    assert cut.claimed_objective > F_max and cut.verification.feasible
    never = sqp.solve(prob, x0, qp_solver="daqp", tol=1e-8, cutoff=(np.inf, kappa))
    assert never.status == "converged" and never.iterations == full.iterations
    assert never.objective == pytest.approx(full.objective, rel=1e-12)


@pytest.mark.parametrize("cutoff", [(1.0,), (1.0, 0.0), (1.0, -1e-3), (np.nan, 1e-3),
                                    (1.0, np.inf), "x", (1.0, "y")])
def test_a_bad_sqp_cutoff_raises(cutoff):
    with pytest.raises(mt.InvalidOptionError, match="cutoff"):
        sqp.solve(PROB4, PROB4.random_feasible(0), qp_solver="daqp", cutoff=cutoff)


def test_sqp_cutoff_tiers_cut_at_the_first_iterate_any_tier_cuts():
    """Tiers ``((F_1, κ_1), (F_2, κ_2))``: the run stops at the first iterate that one
    tier cuts.  A coarse tier that never cuts (``F_1 = inf``) leaves the fine tier's cut
    as it is alone; a fine tier that never cuts leaves the coarse tier's."""
    prob = problem("grid:5x5")
    x0 = prob.random_feasible(3)
    full = sqp.solve(prob, x0, qp_solver="daqp", tol=1e-8)
    below = full.objective * (1 - 1e-3)
    coarse = sqp.solve(prob, x0, qp_solver="daqp", tol=1e-8, cutoff=(below, 1e-2))
    fine = sqp.solve(prob, x0, qp_solver="daqp", tol=1e-8, cutoff=(below, 1e-5))
    assert coarse.status == fine.status == "cutoff"
    assert coarse.iterations < fine.iterations < full.iterations
    for tiers, alone in ((((np.inf, 1e-2), (below, 1e-5)), fine),
                         (((below, 1e-2), (np.inf, 1e-5)), coarse),
                         (((below, 1e-2), (below, 1e-5)), coarse)):
        cut = sqp.solve(prob, x0, qp_solver="daqp", tol=1e-8, cutoff=tiers)
        assert (cut.status, cut.iterations) == ("cutoff", alone.iterations)
        assert cut.claimed_objective == pytest.approx(alone.claimed_objective, rel=1e-12)
    with pytest.raises(mt.InvalidOptionError, match="cutoff"):
        sqp.solve(prob, x0, qp_solver="daqp", cutoff=((below, 1e-2), (below, 0.0)))


def test_a_trend_tier_extrapolates_the_last_decreases_by_hand():
    """``(F_max, κ, c)`` cuts where ``f - c Δ > F_max`` (and the residual is ``<= κ``),
    ``Δ`` the largest decrease of the last three iterations, and only after four."""
    from meetingtime.solvers.sqp import cutoff_stops

    halving = [16.0, 8.0, 4.0, 2.0, 1.0]  # Δ = 4: f - 1 Δ = -3
    assert cutoff_stops(((-4.0, np.inf, 1.0),), 1.0, 1.0, halving)
    assert not cutoff_stops(((-2.0, np.inf, 1.0),), 1.0, 1.0, halving)
    assert cutoff_stops(((-0.5, np.inf, 0.25),), 1.0, 1.0, halving)  # 1 - 0.25 * 4 = 0
    assert not cutoff_stops(((-4.0, 1e-3, 1.0),), 1.0, 1.0, halving)  # residual 1 > κ
    assert not cutoff_stops(((-4.0, np.inf, 1.0),), 2.0, 1.0, halving[:4])  # three iterations only
    assert cutoff_stops(((0.5, 2.0),), 1.0, 1.0, halving[:2])  # a plain tier: f > F_max, kkt <= κ
    # tiers are tested each on the iterate itself: a trend tier's extrapolation does not
    # carry over to the next tier (f = 1 > 0.5 cuts by the plain tier after it)
    assert cutoff_stops(((-2.0, np.inf, 1.0), (0.5, 2.0)), 1.0, 1.0, halving)
    stalled = [16.0, 8.0, 4.0, 4.0, 4.0]  # two rejected steps: Δ is still 4
    assert not cutoff_stops(((3.0, np.inf, 1.0),), 4.0, 1.0, stalled)
    assert cutoff_stops(((3.0, np.inf, 1.0),), 4.0, 1.0, [*stalled, 4.0])  # no decrease left


def test_sqp_trend_tier_cuts_where_the_uncut_runs_trajectory_says():
    """The iteration a trend tier stops SQP at is the one the uncut run's objectives give
    by the rule of :func:`solvers.sqp.cutoff_stops`, computed here independently; ``F_max = -inf``
    cuts right after the fourth iteration and ``F_max = inf`` never."""
    from meetingtime.solvers.result import restore_feasibility

    prob = problem("grid:5x5")
    x0 = prob.random_feasible(3)
    seen: list[float] = []
    full = sqp.solve(prob, x0, qp_solver="daqp", tol=1e-8,
                     callback=lambda x, f: seen.append(f))
    trail = [prob.objective(restore_feasibility(prob, x0)), *seen]
    c, F_max = 2.0, full.objective * (1 - 1e-3)  # below the minimum: cut in its end game
    expect = next(it for it in range(5, len(trail) + 1)
                  if trail[it - 1] - c * max(trail[k - 1] - trail[k]
                                             for k in range(it - 3, it)) > F_max)
    cut = sqp.solve(prob, x0, qp_solver="daqp", tol=1e-8, cutoff=(F_max, np.inf, c))
    assert cut.status == "cutoff" and not cut.success
    assert cut.iterations == expect < full.iterations
    assert cut.claimed_objective == pytest.approx(trail[expect - 1], rel=1e-12)
    early = sqp.solve(prob, x0, qp_solver="daqp", tol=1e-8, cutoff=(-np.inf, np.inf, c))
    assert (early.status, early.iterations) == ("cutoff", 5)
    never = sqp.solve(prob, x0, qp_solver="daqp", tol=1e-8, cutoff=(np.inf, np.inf, c))
    assert never.status == "converged" and never.iterations == full.iterations
    for bad in ((F_max, np.inf, -1.0), (F_max, np.inf, 0.0), (F_max, 1e-3, np.nan)):
        with pytest.raises(mt.InvalidOptionError, match="cutoff"):
            sqp.solve(prob, x0, qp_solver="daqp", cutoff=bad)


def test_hop_trend_tiers_are_read_written_and_passed_to_the_solves(tmp_path):
    """A hop cutoff with a trend tier ``(δ, κ, c)``: normalised (``c = 0`` is the pair),
    written ``"0/inf/5"`` and read back (also from the CSV, where ``κ = inf`` is no Python
    literal), and every solve after the first gets ``((1 + δ) F_inc, κ, c)``."""
    from meetingtime.bench.hopping import load_rows, write_report
    from meetingtime.solvers.cutoff import check_cutoff, format_cutoff, parse_cutoff

    tiers = check_cutoff(((1e-4, 1e-3), (0, np.inf, 5)))
    assert tiers == ((1e-4, 1e-3), (0.0, np.inf, 5.0))
    assert check_cutoff((0, 1e-3, 0)) == (0.0, 1e-3)
    assert format_cutoff(tiers, "/") == "0.0001/0.001;0/inf/5"
    assert parse_cutoff("0.0001/0.001;0/inf/5", "/") == tiers
    assert parse_cutoff("0,inf,5,polish") == (0.0, np.inf, 5.0, "polish")
    for bad in ((0, np.inf), (0, 1e-3, -1), (0, np.inf, 0), (0, 1e-3, np.inf)):
        with pytest.raises(mt.InvalidOptionError, match="cutoff"):
            check_cutoff(bad)
    row = {"grid": "g", "method": "sqp", "qp_solver": "daqp", "alpha": 1.0, "index": 0,
           "status": "ok", "feasible": True, "objective": 10.0, "seconds": 10.0, "hops": 3,
           "radius": None, "intensify": None, "trajectory": "2.0:10.0", "cut": 2}
    write_report([{**row, "cutoff": tiers}, {**row, "index": 1, "cutoff": "0/inf/5"}],
                 tmp_path, n_runs=2, workers=1)
    got = [r["cutoff"] for r in load_rows(tmp_path / "hopping.csv")]
    assert got == [tiers, (0.0, np.inf, 5.0)]
    prob = PROB4
    local, given = _scripted_local(prob, [(10.0, "converged"), (9.0, "converged"),
                                          (12.0, "cutoff")])
    basin_hopping(prob, local, prob.random_feasible(1), hops=2, alpha=1.0, seed=0,
                  cutoff=tiers)
    assert given[0] is None
    for g, f_inc in zip(given[1:], (10.0, 9.0), strict=True):
        assert g[0] == pytest.approx((f_inc * (1 + 1e-4), 1e-3))
        assert g[1] == pytest.approx((f_inc, np.inf, 5.0))


def test_hop_cutoff_tiers_are_normalised_written_and_read_back():
    """A tiered hop cutoff normalises (one tier is ``(δ, κ)``), is written with ``;``
    between its tiers and parsed back to the same value; a malformed one raises."""
    from meetingtime.solvers.cutoff import check_cutoff, cutoff_tiers, format_cutoff, parse_cutoff

    assert check_cutoff(((0.01, 1e-3),)) == (0.01, 1e-3)
    two = check_cutoff(((2e-4, 1e-3), (0, 1e-5)))
    assert two == ((2e-4, 1e-3), (0.0, 1e-5))
    assert cutoff_tiers(two) == (two, "all")
    assert cutoff_tiers((0, 1e-3, "polish")) == (((0.0, 1e-3),), "polish")
    assert cutoff_tiers(None) == ((), "all")
    for c in (two, (*two, "polish"), (0.0, 1e-3), (0.0, 1e-3, "polish")):
        for sep in (",", "/"):
            assert parse_cutoff(format_cutoff(c, sep), sep) == c
    assert format_cutoff(two) == "0.0002,0.001;0,1e-05"
    assert parse_cutoff("2e-4,1e-3;0,1e-5,polish") == (*two, "polish")
    for bad in ("0,1e-3;", "0,1e-3;1", "0,1e-3,polish;0,1e-4", "0,1e-3;0,-1"):
        with pytest.raises(mt.InvalidOptionError, match="cutoff"):
            parse_cutoff(bad)
    with pytest.raises(mt.InvalidOptionError, match="cutoff"):
        check_cutoff(((0.01, 1e-3), (0.01,)))


def test_hop_cutoff_tiers_pass_each_tiers_threshold_to_the_solves():
    """With tiers ``((δ_1, κ_1), (δ_2, κ_2))`` every solve after the first gets
    ``(((1 + δ_1) F_inc, κ_1), ((1 + δ_2) F_inc, κ_2))``, the polishes' too."""
    prob = PROB4
    local, given = _scripted_local(prob, [(10.0, "converged"), (9.0, "converged"),
                                          (9.5, "converged"), (12.0, "cutoff")])
    basin_hopping(prob, local, prob.random_feasible(1), hops=1, alpha=1.0, seed=0,
                  intensify=(0.5, 1), cutoff=((0.01, 3e-3), (0.0, 1e-5)))
    assert given[0] is None
    for g, f_inc in zip(given[1:], (10.0, 9.0, 9.0), strict=True):
        assert np.allclose(g, ((f_inc * 1.01, 3e-3), (f_inc, 1e-5)))


def test_the_cli_takes_a_tiered_hop_cutoff_and_rejects_a_malformed_one(capsys):
    import json

    assert main(["design", "--graph", "grid:3x3", "--qp-solver", "daqp", "--hops", "3",
                 "--hop-alpha", "1", "--hop-cutoff", "0.01,1e-2;0,1e-5", "--json"]) == 0
    hop = json.loads(capsys.readouterr().out)["hopping"]
    assert hop["hops"] == 3 and len(hop["history"]) == 4
    assert hop["cut"] == sum(h["status"] == "cutoff" for h in hop["history"])
    for bad in ("0.01,1e-2;", "0.01,1e-2;0", "0.01,1e-2;0,-1"):
        with pytest.raises(SystemExit):
            main(["design", "--graph", "grid:2x2", "--hop-cutoff", bad])


def _scripted_local(prob, script):
    """A local method that returns ``script``'s ``(objective, status)`` pairs in turn (a
    real SQP result with those two fields replaced) and records the cutoff of each call."""
    base = sqp.solve(prob, prob.random_feasible(0), qp_solver="daqp", tol=1e-8)
    script, given = iter(script), []

    def local(x, limit, **kw):
        given.append(kw.get("cutoff"))
        f, status = next(script)
        return dataclasses.replace(base, objective=f, status=status,
                                   success=status == "converged")

    return local, given


def test_hop_cutoff_passes_the_incumbents_threshold_to_every_solve_after_the_first():
    """A scripted local method records the cutoff it is given: none for the first solve,
    then ``((1 + δ) F_inc, κ)`` with the incumbent at each call, in the inner polish too
    (its incumbent: the minimum it polishes); a cut solve is never accepted and is counted."""
    prob = PROB4
    local, given = _scripted_local(prob, [(10.0, "converged"), (9.0, "converged"),
                                          (9.5, "converged"), (12.0, "cutoff"),
                                          (8.0, "converged"), (8.5, "converged")])
    res = basin_hopping(prob, local, prob.random_feasible(1), hops=2, alpha=1.0, seed=0,
                        intensify=(0.5, 1), cutoff=(0.01, 3e-3))
    hist = res.extras["hopping"]["history"]
    # 10 (first; polished: 9, a new best, then 9.5 fails), 12 cut, 8 (polished: 8.5 fails)
    assert [h["objective"] for h in hist] == [10.0, 9.0, 9.5, 12.0, 8.0, 8.5]
    assert given[0] is None
    assert given[1] == pytest.approx((10.0 * 1.01, 3e-3))  # the polish of 10
    assert given[2] == pytest.approx((9.0 * 1.01, 3e-3))   # ... of 9 (the inner incumbent)
    assert given[3] == pytest.approx((9.0 * 1.01, 3e-3))   # a restart, incumbent 9
    assert given[5] == pytest.approx((8.0 * 1.01, 3e-3))   # the polish of 8
    assert [h["accepted"] for h in hist][3] is False and res.extras["hopping"]["cut"] == 1
    assert res.objective == 8.0


def test_a_polish_only_cutoff_leaves_the_outer_hops_uncut():
    """``cutoff=(δ, κ, "polish")``: the same scripted run as above, but the restart (the
    outer hop after the first) gets no cutoff while every polish solve gets the polish's
    threshold; without ``intensify`` it is an error (it would cut nothing)."""
    prob = PROB4
    local, given = _scripted_local(prob, [(10.0, "converged"), (9.0, "converged"),
                                          (9.5, "converged"), (12.0, "converged"),
                                          (8.0, "converged"), (8.5, "converged")])
    res = basin_hopping(prob, local, prob.random_feasible(1), hops=2, alpha=1.0, seed=0,
                        intensify=(0.5, 1), cutoff=(0.01, 3e-3, "polish"))
    assert [h["objective"] for h in res.extras["hopping"]["history"]] == \
        [10.0, 9.0, 9.5, 12.0, 8.0, 8.5]
    assert given[0] is None
    assert given[1] == pytest.approx((10.0 * 1.01, 3e-3))  # the polish of 10
    assert given[2] == pytest.approx((9.0 * 1.01, 3e-3))   # ... of 9
    assert given[3] is None and given[4] is None           # the restarts: uncut
    assert given[5] == pytest.approx((8.0 * 1.01, 3e-3))   # the polish of 8
    assert res.objective == 8.0
    with pytest.raises(mt.InvalidOptionError, match="intensify"):
        basin_hopping(prob, local, prob.random_feasible(1), hops=2, alpha=1.0,
                      cutoff=(0.01, 3e-3, "polish"))
    with pytest.raises(mt.InvalidOptionError, match="hop_intensify"):
        design_pursuer(PROB4, method="sqp", qp_solver="daqp", hops=1,
                       hop_cutoff=(0.01, 3e-3, "polish"))


@pytest.mark.parametrize("cutoff", [(-0.1, 1e-3), (0.01, 0.0), (np.inf, 1e-3), (0.01,),
                                    "x", (0.01, 1e-3, "outer"), (0.01, 1e-3, 1.0, 2.0)])
def test_a_bad_hop_cutoff_raises(cutoff):
    with pytest.raises(mt.InvalidOptionError, match="cutoff"):
        design_pursuer(PROB4, method="sqp", qp_solver="daqp", hops=1, hop_cutoff=cutoff)


def test_hop_cutoff_needs_sqp_and_is_not_given_twice():
    with pytest.raises(mt.InvalidOptionError, match="hops > 0"):  # (no hopping: no effect)
        design_pursuer(PROB4, method="sqp", qp_solver="daqp", hop_cutoff=(0.01, 3e-3))
    with pytest.raises(mt.InvalidOptionError, match="sqp"):
        design_pursuer(PROB4, method="slsqp", hops=1, hop_cutoff=(0.01, 3e-3))
    with pytest.raises(mt.InvalidOptionError, match="not both"):
        design_pursuer(PROB4, method="sqp", qp_solver="daqp", hops=1,
                       hop_cutoff=(0.01, 3e-3), cutoff=(1.0, 1e-3))


def test_restarts_with_a_cutoff_through_design_pursuer_and_the_cli(capsys):
    """On the 6 x 6 grid restarts with a tight cutoff (δ = 0) cut some solves and count
    them; every cut solve's record is a ``cutoff`` status, never accepted; the CLI takes
    ``--hop-cutoff`` and rejects a malformed one."""
    import json

    prob = problem("grid:6x6")
    res = design_pursuer(prob, method="sqp", qp_solver="daqp", hops=12, hop_alpha=1.0,
                         seed=1, hop_cutoff=(0.0, 1e-2))
    hop = res.extras["hopping"]
    cut = [h for h in hop["history"] if h["status"] == "cutoff"]
    assert hop["cut"] == len(cut) >= 1
    assert not any(h["accepted"] for h in cut)
    assert res.success and res.verification.feasible
    assert main(["design", "--graph", "grid:3x3", "--qp-solver", "daqp", "--hops", "3",
                 "--hop-alpha", "1", "--hop-cutoff", "0,1e-2", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["hopping"]["cut"] == sum(h["status"] == "cutoff"
                                        for h in out["hopping"]["history"])
    assert main(["design", "--graph", "grid:3x3", "--qp-solver", "daqp", "--hops", "3",
                 "--hop-alpha", "1", "--hop-cutoff", "0,1e-2"]) == 0
    assert re.search(r"3 hop\(s\) \(\d+ improved, \d+ cut\)", capsys.readouterr().out)
    for bad in ("0.01", "-1,1e-3", "0.01,0", "a,b", "0,1e-3,outer", "0,1e-3,polish,1"):
        with pytest.raises(SystemExit):
            main(["design", "--graph", "grid:2x2", "--hop-cutoff", bad])
    assert main(["design", "--graph", "grid:3x3", "--qp-solver", "daqp", "--hops", "2",
                 "--hop-alpha", "1", "--hop-intensify", "0.5,2",
                 "--hop-cutoff", "0,1e-2,polish", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert not any(h["status"] == "cutoff" for h in out["hopping"]["history"]
                   if not h.get("inner"))


def test_a_cutoff_in_the_bench_plan_label_and_csv(tmp_path):
    """``!d/k`` in a plan entry is the configuration's ``hop_cutoff``; two configurations
    told apart by it only are summarised apart, labelled with it, and the CSV keeps it
    (older CSVs without the column read as none)."""
    from bench_helpers import drop_column
    from meetingtime.bench.hopping import _plan, load_rows, run_hopping, summarise, write_report

    plan = _plan("sqp/daqp:1+0.5/15!0.01/1e-3,sqp/daqp:1!0.02/3e-3")
    assert [c[6] for c in plan] == [(0.01, 1e-3), (0.02, 3e-3)]
    assert _plan("sqp/daqp:1+0.5/15~0.01!0.01/1e-3")[0][5:] == (0.01, (0.01, 1e-3), 1, False,
                                                              0.0)
    assert _plan("sqp/daqp:1+0.5/15!0/1e-3/polish")[0][6] == (0.0, 1e-3, "polish")
    with pytest.raises(argparse.ArgumentTypeError, match="needs an intensification"):
        _plan("sqp/daqp:1!0/1e-3/polish")
    row = {"grid": "g", "method": "sqp", "qp_solver": "daqp", "alpha": 1.0, "index": 0,
           "status": "ok", "feasible": True, "objective": 10.0, "seconds": 10.0, "hops": 3,
           "radius": None, "intensify": None, "trajectory": "2.0:10.0", "cut": 2}
    rows = [{**row, "cutoff": (0.01, 1e-3)}, {**row, "trajectory": "4.0:10.0", "cut": 0}]
    _, summ = summarise(rows)
    assert [(s["cutoff"], s["ert_seconds"], s["mean_cut"]) for s in summ] == \
        [((0.01, 1e-3), 2.0, 2.0), (None, 4.0, 0.0)]
    write_report(rows, tmp_path, n_runs=1, workers=1)
    text = (tmp_path / "hopping.md").read_text()
    assert ("sqp (daqp) restarts, solves cut at KKT <= 0.001 above (1 + 0.01) x the "
            "incumbent | 1 | 10 | 3.0 (2.0 cut) | 1 |") in text
    assert "| sqp (daqp) restarts | 1 | 10 | 3.0 | 1 |" in text
    assert [r["cutoff"] for r in load_rows(tmp_path / "hopping.csv")] == [(0.01, 1e-3), None]
    polish = [{**row, "intensify": (0.5, 15), "cutoff": (0.0, 1e-3, "polish")}]
    write_report(polish, tmp_path / "p", n_runs=1, workers=1)
    assert ("polished by hopping α=0.5 (patience 15), the polishes' solves cut at KKT <= "
            "0.001 above (1 + 0) x the incumbent") in (tmp_path / "p" / "hopping.md").read_text()
    assert load_rows(tmp_path / "p" / "hopping.csv")[0]["cutoff"] == (0.0, 1e-3, "polish")
    drop_column(tmp_path / "hopping.csv", tmp_path / "old.csv", "cutoff")  # an older CSV
    assert [r["cutoff"] for r in load_rows(tmp_path / "old.csv")] == [None, None]
    # a real (short) run through the harness: the row records the cut solves
    got = run_hopping((4,), n_runs=1, budget={4: 3.0}, progress=False,
                      plan=_plan("sqp/daqp:1!0/1e-2"))
    assert got[0]["status"] == "ok" and got[0]["cutoff"] == "0/0.01"
    assert int(got[0]["cut"]) >= 0 and got[0]["feasible"]


def test_tiered_cutoffs_survive_the_bench_csv(tmp_path):
    """A tiered cutoff written to ``hopping.csv`` (as the tuple, or as the plan writes it)
    reads back as the same tiers, so ``--merge`` and ``--from-csv`` take such a CSV; a cell
    that is no cutoff is an error naming the file and line."""
    from meetingtime.bench.hopping import load_rows, write_report

    tiers = ((1e-4, 1e-3), (1e-5, 1e-5))
    row = {"grid": "g", "method": "sqp", "qp_solver": "daqp", "alpha": 1.0, "index": 0,
           "status": "ok", "feasible": True, "objective": 10.0, "seconds": 10.0, "hops": 3,
           "radius": None, "intensify": None, "trajectory": "2.0:10.0", "cut": 2}
    rows = [{**row, "cutoff": tiers}, {**row, "index": 1, "cutoff": "1e-4/1e-3;1e-5/1e-5"},
            {**row, "index": 2, "cutoff": (0.0, 1e-3, "polish"),
             "intensify": (0.5, 15)}]
    write_report(rows, tmp_path, n_runs=3, workers=1)
    got = [r["cutoff"] for r in load_rows(tmp_path / "hopping.csv")]
    assert got == [tiers, tiers, (0.0, 1e-3, "polish")]
    text = (tmp_path / "hopping.csv").read_text()
    assert text.count(",0.0001/0.001;1e-05/1e-05,") == 2  # (the plan's form, both rows)
    tuples = tmp_path / "tuples.csv"  # (as CSVs before the cells were normalised wrote it)
    tuples.write_text(text.replace(",0.0001/0.001;1e-05/1e-05,",
                                   ',"((0.0001, 0.001), (1e-05, 1e-05))",', 1))
    assert [r["cutoff"] for r in load_rows(tuples)][:2] == [tiers, tiers]
    bad = tmp_path / "bad.csv"
    bad.write_text(text.replace(",0.0001/0.001;1e-05/1e-05,", ',"((0.0001, 0.001)",', 1))
    with pytest.raises(mt.InvalidOptionError, match=r"bad.csv: line 2: not a cutoff"):
        load_rows(bad)


def test_a_merged_or_rereported_hopping_csv_keeps_its_cells(tmp_path):
    """``--merge`` and ``--from-csv`` write the rows they read back as they were: a kept row
    of a mixed radius stays ``"2|1"``, an empty polish gap or focus empty (``load_rows``
    parses them to ``(2, 1)`` and ``0.0``, which were written out as such before), so the
    CSV of a merged run has one form per column."""
    from meetingtime.bench.hopping import _plan, load_rows, run_hopping, write_report

    plan = _plan("sqp/daqp:0.02!2e-4/1e-3;0/inf/10:2|1")
    got = run_hopping((4,), n_runs=1, budget={4: 2.0}, progress=False, plan=plan)
    write_report(got, tmp_path / "a", n_runs=1, workers=1)
    first = (tmp_path / "a" / "hopping.csv").read_text()
    kept = load_rows(tmp_path / "a" / "hopping.csv")
    again = run_hopping((4,), n_runs=1, budget={4: 2.0}, progress=False, plan=plan,
                        done=kept)
    assert [r["objective"] for r in again] == [r["objective"] for r in kept]  # none rerun
    assert again[0]["radius"] == "2|1" and again[0]["polish_gap"] == ""
    write_report(again, tmp_path / "b", n_runs=1, workers=1)
    write_report(kept, tmp_path / "c", n_runs=1, workers=1)  # (what --from-csv does)
    for d in "bc":
        assert (tmp_path / d / "hopping.csv").read_text() == first


def test_bench_hopping_saves_each_runs_best_chain_and_it_verifies(tmp_path):
    """``run_hopping(save_chains=DIR)``: each row names its CSV in ``chain``; the chain read
    back is feasible and its objective, recomputed by the problem's independent check, is
    the row's objective (so a reported minimum can be checked and reused)."""
    from meetingtime.bench.hopping import _plan, run_hopping
    from meetingtime.solvers.problems import build_problem

    got = run_hopping((4,), n_runs=2, budget={4: 2.0}, progress=False,
                      plan=_plan("sqp/daqp:1"), save_chains=tmp_path / "chains")
    assert len(got) == 2 and len({r["chain"] for r in got}) == 2
    prob = build_problem("grid:4x4", "rw")
    for row in got:
        assert row["status"] == "ok" and row["chain"].startswith("4x4_")
        P = np.loadtxt(tmp_path / "chains" / row["chain"], delimiter=",")
        check = prob.verify(P)
        assert check.feasible
        assert check.objective == pytest.approx(row["objective"], rel=1e-9)


def test_bench_hopping_from_a_chain_starts_every_run_there(tmp_path):
    """``run_hopping(from_chain=PATH)``: every replicate starts from the chain (its first
    solve ends at once at the chain's minimum, so no run ends above it), the rows name it
    in ``start``, and the report says so; ``check_from_chain`` rejects a chain of another
    grid, an infeasible one, two grid sides and a plan that starts from a library."""
    from meetingtime.bench.hopping import _plan, check_from_chain, run_hopping, write_report
    from meetingtime.solvers import design_pursuer
    from meetingtime.solvers.problems import build_problem

    from meetingtime.io import save_chain

    prob = build_problem("grid:4x4", "rw")
    start = design_pursuer(prob, method="sqp", qp_solver="daqp", seed=3)
    path = tmp_path / "start.csv"
    save_chain(str(path), start.P)
    plan = _plan("sqp/daqp:0.3")
    assert check_from_chain(path, (4,), plan) == str(path)
    got = run_hopping((4,), n_runs=2, budget={4: 2.0}, progress=False, plan=plan,
                      from_chain=check_from_chain(path, (4,), plan))
    assert [r["start"] for r in got] == ["chain:start.csv"] * 2
    for row in got:
        assert row["status"] == "ok" and row["feasible"]
        assert row["objective"] <= start.objective * (1 + 1e-9)
        # the first improvement recorded is the chain's own minimum (a hop only lowers it)
        first = float(row["trajectory"].split(";")[0].split(":")[1])
        assert first == pytest.approx(start.objective, rel=1e-7)
    # --merge keeps rows of the same start only: not a chain's rows in a run without it
    with pytest.raises(mt.InvalidOptionError, match=r"a row starts from 'chain:start\.csv'"):
        run_hopping((4,), n_runs=2, budget={4: 2.0}, progress=False, plan=plan, done=got)
    with pytest.raises(mt.InvalidOptionError, match=r"this run from chain:other\.csv"):
        run_hopping((4,), n_runs=2, budget={4: 2.0}, progress=False, plan=plan, done=got,
                    from_chain=str(tmp_path / "other.csv"))
    again = run_hopping((4,), n_runs=2, budget={4: 2.0}, progress=False, plan=plan,
                        done=got, from_chain=str(path))
    assert [r["objective"] for r in again] == [r["objective"] for r in got]  # none rerun
    write_report(got, tmp_path / "r", n_runs=2, workers=1)
    assert "`--from-chain`: every replicate from the chain" in \
        (tmp_path / "r" / "hopping.md").read_text()
    other = tmp_path / "other.csv"
    save_chain(str(other), np.eye(9))
    bad = tmp_path / "bad.csv"
    save_chain(str(bad), start.P * 2)
    for args, words in [((other, (4,), plan), "not a chain of the 4 x 4"),
                        ((bad, (4,), plan), "not a feasible pursuer"),
                        ((path, (4, 6), plan), "one grid side"),
                        ((path, (4,), _plan("sqp-lbfgs@annuli/piqp:0.02")), "@patterns")]:
        with pytest.raises(mt.InvalidOptionError, match=words):
            check_from_chain(*args)


def test_load_rows_rejects_a_row_that_does_not_fit_its_header(tmp_path):
    """Two hopping.csv files of different columns concatenated: a clear error naming the
    line, not a float-conversion traceback; a cell that does not parse likewise."""
    from meetingtime.bench.hopping import load_rows

    from meetingtime import InvalidOptionError

    head = "grid,method,qp_solver,alpha,index,feasible,objective,kkt,seconds,wall_seconds"
    row = "8x8,sqp,daqp,1.0,0,True,73.0,1e-9,10.0,11.0"
    good = tmp_path / "good.csv"
    good.write_text(f"{head}\n{row}\n")
    assert load_rows(good)[0]["objective"] == 73.0
    for name, text, words in [("longer", f"{head}\n{row},extra.csv\n", "more cells"),
                              ("shorter", f"{head}\n{row.rsplit(',', 1)[0]}\n", "fewer cells"),
                              ("nan", f"{head}\n{row.replace('73.0', 'abc')}\n", "line 2"),
                              ("column", head.replace("alpha", "beta") + f"\n{row}\n",
                               "no column 'alpha'")]:
        bad = tmp_path / f"{name}.csv"
        bad.write_text(text)
        with pytest.raises(InvalidOptionError, match=words):
            load_rows(bad)


def test_mixed_radii_draw_the_radius_first_then_make_that_radius_move():
    """``radius=(r_1, r_2)``: each hop draws its radius uniformly from the tuple, then
    makes the single-radius move with the generator's next draws; over a few seeds both
    radii are drawn, and every move is feasible."""
    prob = problem("ring:24")
    x = prob.random_feasible(3)
    radii, drawn = (3, 0), set()
    for seed in range(8):
        mixed = BallPerturbation(prob, 0.02, radii, np.random.default_rng(seed))(x.copy())
        rng = np.random.default_rng(seed)
        r = radii[int(rng.integers(len(radii)))]
        drawn.add(r)
        single = BallPerturbation(prob, 0.02, r, rng)(x.copy())
        assert np.array_equal(mixed, single)
        P = prob.to_matrix(mixed)
        assert np.abs(P.sum(1) - 1).max() < 1e-12 and mixed.min() > 0
    assert drawn == set(radii)
    # one radius in a sequence is that radius: the draws of the single-radius move
    assert np.array_equal(BallPerturbation(prob, 0.02, [2], np.random.default_rng(1))(x),
                          BallPerturbation(prob, 0.02, 2, np.random.default_rng(1))(x))


def test_check_radius_normalises_and_rejects_bad_radii():
    from meetingtime.solvers.hopping import check_radius, format_radius

    assert check_radius(None) is None and check_radius(4) == 4 and check_radius([4]) == 4
    assert check_radius([4, 2]) == (4, 2) and check_radius(np.array([1, 0])) == (1, 0)
    assert [format_radius(r) for r in (None, 4, (4, 2))] == ["", "4", "4|2"]
    for bad in (-1, 1.5, True, (), (4, -1), (4, None), (4, 2.5), "4", (4, True)):
        with pytest.raises(mt.InvalidOptionError, match="radius"):
            check_radius(bad)
    prob = problem("grid:3x3")
    with pytest.raises(mt.InvalidOptionError, match="radius"):
        design_pursuer(prob, method="sqp", qp_solver="daqp", hops=1, hop_radius=(1, -1))


def test_mixed_radii_through_design_pursuer_the_cli_and_the_bench_plan(capsys, tmp_path):
    """``hop_radius=(1, 0)`` runs (the record keeps the tuple; the same seed gives the same
    run), the CLI reads ``--hop-radius 1,0``, the bench plan ``:4|2`` (a CSV cell
    ``4|2``, read back as the tuple, labelled ``r=4|2``)."""
    import json

    from meetingtime.bench.hopping import _plan, load_rows, write_report

    prob = problem("grid:3x3")
    runs = [design_pursuer(prob, method="sqp", qp_solver="daqp", hops=4, hop_alpha=0.05,
                           hop_radius=[1, 0], seed=3) for _ in range(2)]
    assert runs[0].extras["hopping"]["radius"] == (1, 0)
    assert runs[0].objective == runs[1].objective and runs[0].verification.feasible
    assert [h["objective"] for h in runs[0].extras["hopping"]["history"]] == \
        [h["objective"] for h in runs[1].extras["hopping"]["history"]]
    assert main(["design", "--graph", "grid:3x3", "--qp-solver", "daqp", "--hops", "2",
                 "--hop-alpha", "0.05", "--hop-radius", "1,0", "--json"]) == 0
    assert json.loads(capsys.readouterr().out)["hopping"]["radius"] == [1, 0]
    for bad in ("1,-1", "1,x", ""):
        with pytest.raises(SystemExit):
            main(["design", "--graph", "grid:3x3", "--hop-radius", bad])
        assert "--hop-radius" in capsys.readouterr().err
    conf = _plan("sqp/daqp:0.02:4|2")[0]
    assert conf[3] == (4, 2)
    with pytest.raises(argparse.ArgumentTypeError):
        _plan("sqp/daqp:0.02:4|-2")
    row = {"grid": "4x4", "method": "sqp", "qp_solver": "daqp", "alpha": 0.02,
           "radius": "4|2", "index": 0, "status": "ok", "feasible": True,
           "objective": 10.0, "kkt": 1e-9, "seconds": 1.0, "hops": 3, "accepted": 1,
           "trajectory": "0.5:10.0", "wall_seconds": 1.5}
    write_report([row], tmp_path, n_runs=1, workers=1)
    assert "ball hopping r=4|2 α=0.02" in (tmp_path / "hopping.md").read_text()
    assert load_rows(tmp_path / "hopping.csv")[0]["radius"] == (4, 2)


def test_focused_centres_draw_from_the_last_improvements_patch():
    """``BallPerturbation(..., focus=q)``: no patch yet, or ``q = 0``, makes the draws of
    the unfocused move; :meth:`focus_on` names the rows changed by more than 0.1 (1-norm),
    and keeps the patch before it when no row changed that much; with ``q = 1`` every
    centre is then a patch node, with ``q = 0.5`` some are and some are not."""
    from meetingtime.solvers.hopping import FOCUS_ROW_CHANGE

    prob = problem("ring:24")
    x = prob.random_feasible(3)
    plain = BallPerturbation(prob, 0.02, (2, 1), np.random.default_rng(4))
    focused = BallPerturbation(prob, 0.02, (2, 1), np.random.default_rng(4), focus=1.0)
    unfocused = BallPerturbation(prob, 0.02, (2, 1), np.random.default_rng(4), focus=0.0)
    for _ in range(3):  # (no improvement yet: the same draws)
        a = plain(x.copy())
        assert np.array_equal(a, focused(x.copy()))
        assert focused.last == plain.last and focused.last[2] is False
    # a change of the rows 5-7 (and a tiny one elsewhere): the patch is 5-7
    P = prob.to_matrix(x)
    Q, R = P.copy(), prob.to_matrix(prob.random_feasible(9))
    Q[5:8] = R[5:8]
    Q[12] = (1 - 1e-3) * P[12] + 1e-3 * R[12]  # (changed by < 0.1: not in the patch)
    change = np.abs(Q - P).sum(1)
    want = np.flatnonzero(change > FOCUS_ROW_CHANGE)
    assert set(want) <= {5, 6, 7} and len(want) >= 2
    for move in (focused, unfocused):
        move.focus_on(prob.from_matrix(P), prob.from_matrix(Q))
    assert np.array_equal(focused.patch, want)
    centres = set()
    for _ in range(20):
        focused(x.copy())
        c, r, is_focused = focused.last
        assert is_focused and c in set(want) and r in (2, 1)
        centres.add(c)
    assert len(centres) > 1  # (drawn among the patch's nodes)
    # q = 0: the unfocused draws even with a patch
    plain = BallPerturbation(prob, 0.02, (2, 1), np.random.default_rng(4))
    for _ in range(3):
        assert np.array_equal(plain(x.copy()), unfocused(x.copy()))
    # a change below the threshold everywhere keeps the patch
    focused.focus_on(prob.from_matrix(P), prob.from_matrix(0.999 * P + 0.001 * Q))
    assert np.array_equal(focused.patch, want)
    # q = 0.5: both kinds of centre over 40 hops
    half = BallPerturbation(prob, 0.02, 2, np.random.default_rng(1), focus=0.5)
    half.focus_on(prob.from_matrix(P), prob.from_matrix(Q))
    kinds = [half(x.copy()) is not None and half.last[2] for _ in range(40)]
    assert 0 < sum(kinds) < 40


def test_focused_hopping_centres_each_focused_hop_on_the_last_improvement():
    """``basin_hopping(..., focus=1)`` on the 4 x 4 grid: before the first improvement
    after the first solve every centre is uniform; after it every hop is focused and its
    centre is a node whose row the last improvement changed by more than 0.1 (recomputed
    here from the local minima in order, independently of the move's state); the counts
    in ``extras`` agree with the records."""
    from meetingtime.solvers.hopping import FOCUS_ROW_CHANGE

    prob = PROB4
    mins = []

    def local(x, limit):
        res = sqp.solve(prob, x, qp_solver="daqp", tol=1e-8, time_limit=limit)
        mins.append(res.P.copy())
        return res

    res = basin_hopping(prob, local, prob.random_feasible(0), hops=15, alpha=0.02,
                        radius=1, focus=1.0, seed=0)
    hist = res.extras["hopping"]["history"]
    assert len(hist) == len(mins) and "centre" not in hist[0]
    patch, inc, improved = None, 0, 0
    for k, h in enumerate(hist[1:], start=1):
        assert h["radius"] == 1 and 0 <= h["centre"] < prob.n
        if patch is None:
            assert h["focused"] is False
        else:
            assert h["focused"] is True and h["centre"] in patch
        if h["accepted"]:
            improved += 1
            changed = np.flatnonzero(np.abs(mins[k] - mins[inc]).sum(1) > FOCUS_ROW_CHANGE)
            patch = set(changed) if changed.size else patch
            inc = k
    assert improved >= 1 and patch is not None  # (the test reaches a focused hop)
    hop = res.extras["hopping"]
    assert hop["centred"] == len(hist) - 1
    assert hop["centred_accepted"] == sum(bool(h["accepted"]) for h in hist[1:])
    assert hop["focused"] == sum(bool(h.get("focused")) for h in hist)
    assert hop["focused_accepted"] == sum(bool(h.get("focused") and h["accepted"])
                                          for h in hist)


def test_hop_focus_options_are_checked_and_reach_the_cli_and_the_bench(capsys, tmp_path):
    """``hop_focus`` is a probability and needs a ball and hops (InvalidOptionError);
    the CLI's ``--hop-focus`` and the bench plan's ``:4|2^0.5`` reach ``design_pursuer``;
    the report labels it and counts the focused hops; the CSV cell reads back."""
    import json

    from meetingtime.bench.hopping import _plan, load_rows, summarise, write_report
    from meetingtime.solvers.hopping import check_focus

    assert check_focus(0.5, 2) == 0.5 and check_focus(0, None) == 0.0
    for bad in (-0.1, 1.5, True, "x", None):
        with pytest.raises(mt.InvalidOptionError, match="probability"):
            check_focus(bad, 2)
    prob = problem("grid:3x3")
    with pytest.raises(mt.InvalidOptionError, match="radius"):
        design_pursuer(prob, method="sqp", qp_solver="daqp", hops=2, hop_focus=0.5)
    with pytest.raises(mt.InvalidOptionError, match="hops"):
        design_pursuer(prob, method="sqp", qp_solver="daqp", hop_radius=1, hop_focus=0.5)
    res = design_pursuer(prob, method="sqp", qp_solver="daqp", hops=4, hop_alpha=0.05,
                         hop_radius=1, hop_focus=1.0, seed=3)
    start = res.extras["starts"][0]
    assert start["focused"] == res.extras["hopping"]["focused"]
    assert 0 <= start["focused_accepted"] <= start["focused"] <= start["centred"] == 4
    assert start["focused_accepted"] <= start["centred_accepted"]
    assert main(["design", "--graph", "grid:3x3", "--qp-solver", "daqp", "--hops", "2",
                 "--hop-alpha", "0.05", "--hop-radius", "1", "--hop-focus", "1",
                 "--json"]) == 0
    assert "focused" in json.loads(capsys.readouterr().out)["hopping"]
    for bad in ("2", "-1", "x"):
        with pytest.raises(SystemExit):
            main(["design", "--graph", "grid:3x3", "--hops", "2", "--hop-focus", bad,
                  "--hop-radius", "1"])
        assert "--hop-focus" in capsys.readouterr().err
    assert main(["design", "--graph", "grid:3x3", "--hops", "2", "--hop-focus", "0.5"]) == 2
    assert "radius" in capsys.readouterr().err
    conf = _plan("sqp/daqp:0.02:4|2^0.5")[0]
    assert conf[3] == (4, 2) and conf[9] == 0.5
    assert _plan("sqp/daqp:0.02:4")[0][9] == 0.0
    for bad in ("sqp/daqp:0.02:4^2", "sqp/daqp:0.02:^0.5", "sqp/daqp:0.02:4^x"):
        with pytest.raises(argparse.ArgumentTypeError):
            _plan(bad)
    row = {"grid": "4x4", "method": "sqp", "qp_solver": "daqp", "alpha": 0.02,
           "radius": "4|2", "focus": 0.5, "index": 0, "status": "ok", "feasible": True,
           "objective": 10.0, "kkt": 1e-9, "seconds": 1.0, "hops": 3, "accepted": 1,
           "centred": "2/6", "focused": "1/2", "trajectory": "0.5:10.0",
           "wall_seconds": 1.5}
    write_report([row, {**row, "index": 1, "centred": "0/5", "focused": "0/3"},
                  {**row, "index": 2, "centred": "", "focused": "2/4"}], tmp_path,
                 n_runs=3, workers=1)
    text = (tmp_path / "hopping.md").read_text()
    # (the others: of the rows with both cells only)
    assert "hop_focus=0.5" in text and "3 of 9 focused improved, 1 of 6 others" in text
    back = load_rows(tmp_path / "hopping.csv")
    assert back[0]["focus"] == 0.5 and back[0]["radius"] == (4, 2)
    # an unfocused row of the same grid is another configuration
    _, summ = summarise([*back, {**back[0], "focus": 0.0, "focused": ""}])
    assert sorted(s["focus"] for s in summ) == [0.0, 0.5]


def test_an_inner_weight_in_the_bench_plan_reaches_design_pursuer(monkeypatch):
    """``method%b``: the plan's ball hops redraw their ball with weight b (``hop_inner``),
    named in the label; a bad weight, or one without a radius, is a usage error."""
    from meetingtime.bench.hopping import _job, _label, _plan, inner_of, patterns_of, relink_of

    from meetingtime import solvers

    assert inner_of("sqp-lbfgs@folded&0.1%0.8") == ("sqp-lbfgs@folded&0.1", 0.8)
    assert inner_of("sqp") == ("sqp", 1.0)
    assert patterns_of("sqp-lbfgs@folded%0.8") == ("sqp-lbfgs", "folded")
    assert relink_of("sqp-lbfgs@folded&0.1%0.8") == ("sqp-lbfgs@folded", 0.1)
    (cfg,) = _plan("sqp-lbfgs@folded%0.8/piqp*2/merge:0.02:6|4")
    assert cfg[0] == "sqp-lbfgs@folded%0.8" and cfg[1] == "piqp" and cfg[3] == (6, 4)
    for bad in ("sqp%0.8/daqp:0.02", "sqp%0/daqp:0.02:4", "sqp%x/daqp:0.02:4",
                "sqp%1.5/daqp:0.02:4"):
        with pytest.raises(argparse.ArgumentTypeError):
            _plan(bad)
    label = _label({"method": "sqp-lbfgs@folded%0.8", "qp_solver": "piqp", "workers": 1,
                    "share": False, "alpha": 0.02, "radius": (6, 4), "intensify": None,
                    "polish_gap": 0.0, "cutoff": None})
    assert label.startswith("sqp-lbfgs (piqp) from the folded starts")
    assert "redrawn with weight β = 0.8 (hop_inner=0.8)" in label
    assert "hop_inner" not in _label({"method": "sqp", "qp_solver": "daqp", "alpha": 0.02,
                                      "radius": 4, "intensify": None})
    seen = {}
    real = solvers.design_pursuer

    def spy(*args, **kw):
        seen.update(kw)
        return real(*args, **kw)

    monkeypatch.setattr(solvers, "design_pursuer", spy)
    row = _job(3, "sqp%0.5", "daqp", 0.02, 1, None, 1, 0, 2.0)
    assert seen["hop_inner"] == 0.5 and seen["method"] == "sqp" and row["feasible"]
