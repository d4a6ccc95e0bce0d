"""``design_pursuer(..., workers=W)``: the starts in worker processes (solvers.api)."""

from __future__ import annotations

import itertools
import math
import time

import numpy as np
import pytest
from meetingtime.relaxations import make_evader
from meetingtime.solvers import design_pursuer

import meetingtime as mt
from meetingtime import graphs
from meetingtime.cli import main


def problem(graph, evader="rw"):
    A = graphs.parse_graph(graph)
    ev = make_evader(evader, A)
    return mt.PursuerProblem(A, ev.P, ev.pi, ev.pi)


PROB4 = problem("grid:4x4")


def _per_start(res):
    return [(s["start"], s["objective"]) for s in res.extras["starts"]]


def test_parallel_starts_reach_what_the_serial_starts_reach():
    """Without a time limit every start is deterministic: in workers it ends where it ends
    in turn, and the best of them is returned (a verified, feasible chain)."""
    kw = dict(method="sqp", qp_solver="daqp", starts=4, seed=3, tol=1e-9)
    serial = design_pursuer(PROB4, **kw)
    par = design_pursuer(PROB4, workers=2, **kw)
    assert [s for s, _ in _per_start(par)] == [s for s, _ in _per_start(serial)]
    for (_, f1), (_, f2) in zip(_per_start(serial), _per_start(par), strict=True):
        assert f2 == pytest.approx(f1, rel=1e-9)
    assert par.objective == pytest.approx(min(f for _, f in _per_start(serial)), rel=1e-9)
    assert par.extras["workers"] == 2 and "workers" not in serial.extras
    v = PROB4.verify(par.P)  # the caller's own problem rechecks the chain from the worker
    assert v.feasible and v.objective == pytest.approx(par.objective, rel=1e-12)


def test_parallel_hopping_uses_the_serial_seeds_per_start():
    """Start i hops with seed (seed, i) in a worker as in turn: with a count of hops (no
    clock) the hops' objectives agree, and start 0 is the run ``workers=1, starts=1``."""
    kw = dict(method="sqp", qp_solver="daqp", seed=5, hops=3, hop_alpha=0.5, tol=1e-8)
    one = design_pursuer(PROB4, starts=1, **kw)
    serial = design_pursuer(PROB4, starts=2, **kw)
    par = design_pursuer(PROB4, starts=2, workers=2, **kw)
    assert par.extras["starts"][0]["objective"] == pytest.approx(one.objective, rel=1e-9)
    for s1, s2 in zip(serial.extras["starts"], par.extras["starts"], strict=True):
        assert s2["hops"] == s1["hops"] == 3
        assert s2["objective"] == pytest.approx(s1["objective"], rel=1e-9)
        # improvements: (seconds since the call began, best so far), the best non-increasing
        imp = s2["improvements"]
        assert imp and all(t >= s2["began"] >= 0 for t, _ in imp)
        assert all(b2 <= b1 for (_, b1), (_, b2) in itertools.pairwise(imp))
        assert imp[-1][1] == pytest.approx(s2["objective"], rel=1e-12)


def test_parallel_budget_is_the_calls_wall_clock():
    """With hopping that would go on for ever, the first ``workers`` starts begin together
    and the later ones never begin: the budget is spent by then."""
    t = time.perf_counter()
    res = design_pursuer(PROB4, method="sqp", qp_solver="daqp", starts=4, workers=2,
                         hops=10**6, hop_alpha=1.0, time_limit=4.0)
    wall = time.perf_counter() - t
    starts = res.extras["starts"]
    assert len(starts) == 2 and [s["start"] for s in starts] == ["maxent", "best_reversible"]
    assert all(s["began"] + s["seconds"] <= 4.0 + 5.0 for s in starts)  # (a hop may overrun)
    assert wall >= 4.0 and all(s["hops"] > 1 for s in starts)
    assert res.objective == min(s["objective"] for s in starts)
    assert math.isfinite(res.objective) and res.verification.feasible


def test_a_workers_error_is_the_same_error_as_in_turn():
    for w in (1, 2):
        with pytest.raises(mt.UnknownMethodError):
            design_pursuer(PROB4, method="sqp", qp_solver="no-such-backend", starts=2,
                           workers=w)


@pytest.mark.parametrize("workers", [0, -1, 1.5, True, "2"])
def test_bad_workers_raise(workers):
    with pytest.raises(mt.InvalidOptionError, match="workers"):
        design_pursuer(PROB4, method="sqp", qp_solver="daqp", starts=2, workers=workers)


def test_a_callback_needs_one_worker():
    with pytest.raises(mt.InvalidOptionError, match="callback"):
        design_pursuer(PROB4, method="sqp", qp_solver="daqp", starts=2, workers=2,
                       callback=lambda *a: None)


def test_one_start_or_one_worker_runs_in_this_process():
    res = design_pursuer(PROB4, method="sqp", qp_solver="daqp", starts=1, workers=2)
    assert "workers" not in res.extras and len(res.extras["starts"]) == 1


def test_cli_design_with_workers(capsys):
    assert main(["design", "--graph", "grid:3x3", "--method", "sqp", "--qp-solver", "daqp",
                 "--starts", "3", "--workers", "2"]) == 0
    out = capsys.readouterr().out
    assert "3 start(s) in 2 worker processes" in out
    f = float(out.split("mean meeting time ")[1].split()[0])
    serial = design_pursuer(problem("grid:3x3"), method="sqp", qp_solver="daqp", starts=3)
    assert f == pytest.approx(serial.objective, rel=1e-8)
    with pytest.raises(SystemExit):
        main(["design", "--graph", "grid:3x3", "--workers", "0"])
    assert "--workers: expected a positive integer" in capsys.readouterr().err
    np.testing.assert_allclose(serial.P.sum(1), 1, atol=1e-9)


def test_workers_in_the_bench_plan_label_csv_and_a_real_run(tmp_path):
    """``*W`` in a plan entry is W independent runs at once; configurations told apart by
    it only are summarised apart, the CSV keeps it (older CSVs without the column read as
    1), and a real run's trajectory is the running minimum over its W runs."""
    from bench_helpers import drop_column
    from meetingtime.bench.hopping import _plan, load_rows, run_hopping, summarise, write_report

    plan = _plan("sqp/daqp*2:1+0.5/15,sqp/daqp:1")
    assert [c[7] for c in plan] == [2, 1] and plan[0][:2] == ("sqp", "daqp")
    with pytest.raises(Exception, match="W >= 1"):
        _plan("sqp/daqp*0:1")
    row = {"grid": "g", "method": "sqp", "qp_solver": "daqp", "alpha": 1.0, "index": 0,
           "status": "ok", "feasible": True, "objective": 10.0, "seconds": 10.0, "hops": 3,
           "radius": None, "intensify": None, "trajectory": "2.0:10.0", "cut": 0}
    rows = [{**row, "workers": 2}, {**row, "trajectory": "4.0:10.0"}]
    _, summ = summarise(rows)
    assert [(s["workers"], s["ert_seconds"]) for s in summ] == [(2, 2.0), (1, 4.0)]
    write_report(rows, tmp_path, n_runs=1, workers=1)
    text = (tmp_path / "hopping.md").read_text()
    assert "| sqp (daqp) x 2 independent runs at once (workers=2) restarts | 1 |" in text
    assert "| sqp (daqp) restarts | 1 |" in text
    assert [r["workers"] for r in load_rows(tmp_path / "hopping.csv")] == [2, 1]
    drop_column(tmp_path / "hopping.csv", tmp_path / "old.csv", "workers")  # an older CSV
    assert [r["workers"] for r in load_rows(tmp_path / "old.csv")] == [1, 1]
    got = run_hopping((4,), n_runs=1, budget={4: 4.0}, progress=False,
                      plan=_plan("sqp/daqp*2:1"))
    r = got[0]
    assert r["status"] == "ok" and int(r["workers"]) == 2 and r["feasible"]
    traj = [tuple(map(float, p.split(":"))) for p in r["trajectory"].split(";")]
    # (strictly lower in the run; equal here when two runs differ below the 10 decimals kept)
    assert all(t2 >= t1 and f2 <= f1 for (t1, f1), (t2, f2) in itertools.pairwise(traj))
    assert traj[-1][1] == pytest.approx(float(r["objective"]), rel=1e-9)
    assert int(r["hops"]) >= 2  # (both runs' hops)


def test_a_start_equal_to_x0_is_not_solved_twice():
    from meetingtime.solvers import starting_points

    pts = starting_points(PROB4, 3, seed=0)
    res = design_pursuer(PROB4, method="sqp", qp_solver="daqp", x0=pts[0][1], starts=2)
    assert [s["start"] for s in res.extras["starts"]] == ["x0", pts[1][0]]
    res = design_pursuer(PROB4, method="sqp", qp_solver="daqp", x0=pts[1][1], starts=3)
    assert [s["start"] for s in res.extras["starts"]] == ["x0", pts[0][0], pts[2][0]]
    other = PROB4.random_feasible(99)
    res = design_pursuer(PROB4, method="sqp", qp_solver="daqp", x0=other, starts=2)
    assert [s["start"] for s in res.extras["starts"]] == ["x0", pts[0][0]]


def test_bench_workers_by_hand_and_a_real_run(tmp_path, capsys):
    """The summary's slowdowns and throughputs from rows made by hand; a real 3 x 3 run
    makes the same minimum in every mode, and its CSV gives the same report back."""
    from meetingtime.bench.workers import load_rows, run_workers, summarise, write_report

    def row(mode, copy, start0, call, solves, began=0.0, f=10.0):
        return {"grid": "4x4", "mode": mode, "copy": copy, "index": 2, "hops": 3,
                "status": "ok", "call_seconds": call, "start0_seconds": start0,
                "start0_began": began, "solves": solves, "objective": f}

    rows = [row("alone", 0, 2.0, 2.0, 4), row("side by side", 0, 3.0, 3.0, 4),
            row("side by side", 1, 2.0, 2.5, 4), row("workers=2", 0, 2.2, 3.5, 8, began=1.0)]
    (s,) = summarise(rows)
    assert (s["alone"], s["pair"], s["worker"], s["began"], s["call"]) == (2.0, 2.5, 2.2, 1.0,
                                                                           3.5)
    assert (s["rate_alone"], s["rate_pair"], s["rate_workers"]) == (2.0, 8 / 3.0, 8 / 3.5)
    assert s["same"]
    (s,) = summarise([*rows[:3], {**rows[3], "objective": 10.5}])
    assert not s["same"]
    (s,) = summarise([*rows[:3], {**rows[3], "status": "crash"}])
    assert not s["complete"]
    got = run_workers((3,), hops=1, replicate=2, progress=False)
    assert [(r["mode"], r["copy"], r["status"]) for r in got] == [
        ("alone", 0, "ok"), ("side by side", 0, "ok"), ("side by side", 1, "ok"),
        ("workers=2", 0, "ok")]
    (s,) = summarise(got)
    assert s["same"] and s["began"] > 0 and s["call"] >= s["began"] + s["worker"]
    write_report(got, tmp_path)
    text = (tmp_path / "workers.md").read_text()
    assert "| 3x3 | 1 |" in text and "| yes |" in text
    assert summarise(load_rows(tmp_path / "workers.csv")) == summarise(got)
    with pytest.raises(SystemExit):
        main(["bench", "workers", "--hops", "-1"])
    assert "expected an integer >= 0" in capsys.readouterr().err


def test_an_error_in_one_worker_ends_the_others():
    """Start 0 fails in its worker (x0 = 0 has the right shape but is no chain: our
    MeetingTimeError) while start 1 would hop for the whole budget: the call raises at
    once, the error it raises in turn, instead of waiting for start 1."""
    bad = np.zeros(PROB4.m)
    for w in (1, 2):
        t = time.perf_counter()
        with pytest.raises(mt.MeetingTimeError):
            design_pursuer(PROB4, method="sqp", qp_solver="daqp", x0=bad, starts=2,
                           workers=w, hops=10**6, hop_alpha=1.0, time_limit=600)
        assert time.perf_counter() - t < 60


def test_x0_of_the_wrong_shape_is_a_clear_error():
    for x0 in (np.ones(3), np.ones((3, 3))):
        with pytest.raises(mt.DimensionMismatchError, match="x0 must be"):
            design_pursuer(PROB4, method="sqp", qp_solver="daqp", x0=x0)


@pytest.mark.parametrize("workers", [1, 2])
def test_a_portfolio_runs_start_i_with_entry_i_mod_k(workers):
    """Start i's local method has the options of entry i mod k, in turn and in workers:
    each start ends where a single call from that start with those options ends."""
    from meetingtime.solvers import starting_points

    kw = dict(method="sqp", qp_solver="daqp", tol=1e-9)
    portfolio = ({}, {"max_iter": 2})
    res = design_pursuer(PROB4, starts=3, workers=workers, portfolio=portfolio, **kw)
    starts = res.extras["starts"]
    assert [s["options"] for s in starts] == [{}, {"max_iter": 2}, {}]
    assert [s["status"] for s in starts] == ["converged", "max_iter", "converged"]
    for (label, x0), s, entry in zip(starting_points(PROB4, 3), starts,
                                     (*portfolio, portfolio[0]), strict=True):
        one = design_pursuer(PROB4, x0=x0, **kw, **entry)
        assert s["start"] == label
        assert s["objective"] == pytest.approx(one.objective, rel=1e-12)
    assert res.status == "converged"  # the best verified start, a converged one here


def test_a_portfolio_entry_is_checked_like_an_option():
    kw = dict(method="sqp", qp_solver="daqp", starts=2)
    for bad in ([], {}, ({"max_iter": 2}, 3), "curvature_backoff"):
        with pytest.raises(mt.InvalidOptionError, match="portfolio"):
            design_pursuer(PROB4, portfolio=bad, **kw)
    with pytest.raises(mt.UnknownMethodError, match="no option curvature_bakoff"):
        design_pursuer(PROB4, portfolio=({}, {"curvature_bakoff": 1.0}), **kw)
    with pytest.raises(mt.InvalidOptionError, match="both as an option and in the portfolio"):
        design_pursuer(PROB4, portfolio=({"max_iter": 3},), max_iter=2, **kw)
    with pytest.raises(mt.InvalidOptionError, match="cutoff"):
        design_pursuer(PROB4, portfolio=({"cutoff": (1.0, 1e-3)},), hops=1,
                       hop_cutoff=(0.01, 1e-3), **kw)
    with pytest.raises(mt.InvalidOptionError, match="callback"):
        design_pursuer(PROB4, portfolio=({"callback": lambda *a: None},), workers=2, **kw)
    with pytest.raises(mt.InvalidOptionError, match="needs as many starts, not 1"):
        design_pursuer(PROB4, method="sqp", qp_solver="daqp", starts=1,
                       portfolio=({}, {"max_iter": 2}))
    with pytest.raises(mt.InvalidOptionError, match="curvature_backoff"):  # the method's check
        design_pursuer(PROB4, portfolio=({}, {"curvature_backoff": 2.0}), **kw)


def test_cli_design_with_a_portfolio(capsys):
    import json

    assert main(["design", "--graph", "grid:3x3", "--method", "sqp", "--qp-solver", "daqp",
                 "--starts", "2", "--portfolio", '[{}, {"max_iter": 1}]', "--json"]) == 0
    starts = json.loads(capsys.readouterr().out)["starts"]
    assert [(s["options"], s["status"]) for s in starts] == [({}, "converged"),
                                                               ({"max_iter": 1}, "max_iter")]
    for bad in ('{"max_iter": 1}', "[]", "[1]", "not json"):
        with pytest.raises(SystemExit):
            main(["design", "--graph", "grid:3x3", "--portfolio", bad])
        assert "the portfolio is a JSON list of option dicts" in capsys.readouterr().err


def test_a_portfolio_in_the_bench_plan():
    """A plan's method ``a+b`` is the portfolio of the named variants of one method."""
    from meetingtime.bench.hopping import _label, _plan, portfolio_of

    assert portfolio_of("sqp") == ("sqp", None)
    assert portfolio_of("sqp+sqp-no-backoff") == ("sqp", [{}, {"curvature_backoff": 1.0}])
    for bad in ("sqp+slsqp", "sqp+", "+sqp"):
        with pytest.raises(mt.InvalidOptionError, match="variants of one method"):
            portfolio_of(bad)
        with pytest.raises(Exception, match="a configuration looks like"):
            _plan(f"{bad}/daqp*2:1")
    with pytest.raises(Exception, match="needs as many runs at once"):
        _plan("sqp+sqp-no-backoff/daqp:1")  # one run: the second variant would never run
    plan = _plan("sqp+sqp-no-backoff/daqp*2:1")
    assert plan[0][:2] == ("sqp+sqp-no-backoff", "daqp") and plan[0][7] == 2
    label = _label({"method": plan[0][0], "qp_solver": "daqp", "workers": 2, "alpha": 1.0,
                    "radius": None})
    assert label.startswith("sqp (daqp) portfolio sqp, sqp-no-backoff (run j: variant j mod 2)")


def test_the_starts_leave_out_a_chain_equal_to_one_before_it():
    """For the RW evader (pi_p = pi_e) the max-entropy chain is the evader and its own
    reversal: the reversal is not a second start (it would differ in its noise only);
    where the reversal differs (the fast evader of the 3 x 3 grid), it is one."""
    from meetingtime.relaxations import max_entropy_chain
    from meetingtime.solvers import starting_points

    np.testing.assert_allclose(max_entropy_chain(PROB4.adjacency, PROB4.pi_p).P, PROB4.P_e,
                               atol=1e-9)
    assert [lab for lab, _ in starting_points(PROB4, 3)] == ["maxent", "best_reversible",
                                                             "random:0"]
    from meetingtime.solvers.problems import build_problem

    fast = build_problem("grid:3x3", "kemeny")
    assert [lab for lab, _ in starting_points(fast, 2)] == ["maxent", "evader_reversal"]


def _recording_local(prob, objectives):
    """A local method that returns ``objectives`` in turn (a real SQP result with the
    objective replaced) and records the point each call starts from."""
    import dataclasses

    from meetingtime.solvers import sqp

    base = sqp.solve(prob, prob.random_feasible(0), qp_solver="daqp", tol=1e-8)
    script, given = iter(objectives), []

    def local(x, limit, **kw):
        given.append(np.array(x, float))
        return dataclasses.replace(base, objective=next(script))

    return local, given


def test_a_hop_solves_from_the_shared_minimum_when_it_is_lower_and_offers_its_own():
    """A store holding 5 (chain ``marker``): the run's first solve (10) is its own; the next
    starts from ``marker`` (5 < 10), is accepted and marked adopted; then the store equals
    the incumbent and the hop is a perturbation again, whose 4 goes to the store."""
    import threading

    from meetingtime.solvers.hopping import SharedIncumbent, basin_hopping

    share = SharedIncumbent({}, threading.Lock())
    marker = PROB4.random_feasible(7)
    assert share.objective() == math.inf and share.chain() is None
    assert not share.offer(math.inf, marker) and share.offer(5.0, marker)
    assert not share.offer(6.0, PROB4.random_feasible(8)) and share.objective() == 5.0
    local, given = _recording_local(PROB4, [10.0, 5.0, 4.0])
    res = basin_hopping(PROB4, local, PROB4.random_feasible(1), hops=2, alpha=0.5, seed=0,
                        share=share)
    hist = res.extras["hopping"]["history"]
    assert [h["objective"] for h in hist] == [10.0, 5.0, 4.0]
    assert [bool(h.get("adopted")) for h in hist] == [False, True, False]
    assert [h["accepted"] for h in hist[1:]] == [True, True]
    np.testing.assert_array_equal(given[1], marker)
    assert not np.allclose(given[2], marker) and res.extras["hopping"]["adopted"] == 1
    assert share.objective() == 4.0 and res.objective == 4.0
    np.testing.assert_allclose(share.chain(), PROB4.from_matrix(res.P))


def test_a_polish_adopts_the_shared_minimum_too():
    """With ``intensify``: the first minimum (10) is polished; the store holds 5 by then,
    so the polish's hop starts from the shared chain, and the polish ends at 5."""
    import threading

    from meetingtime.solvers.hopping import SharedIncumbent, basin_hopping

    share = SharedIncumbent({}, threading.Lock())
    marker = PROB4.random_feasible(7)
    share.offer(5.0, marker)
    local, given = _recording_local(PROB4, [10.0, 5.0, 6.0])
    res = basin_hopping(PROB4, local, PROB4.random_feasible(1), hops=0, alpha=1.0, seed=0,
                        intensify=(0.5, 1), share=share)
    hist = res.extras["hopping"]["history"]
    assert [h["objective"] for h in hist] == [10.0, 5.0, 6.0]
    assert [bool(h.get("inner")) for h in hist] == [False, True, True]
    assert bool(hist[1].get("adopted")) and not hist[2].get("adopted")
    np.testing.assert_array_equal(given[1], marker)
    assert res.objective == 5.0 and res.extras["hopping"]["adopted"] == 1


def test_hop_share_in_workers_design_pursuer_and_the_cli(capsys):
    """Two workers sharing their incumbent through a manager process: the result is
    verified and no worse than either start's, each start counts its adoptions; sharing
    needs workers, starts and hops (an error otherwise), in the API and the CLI."""
    res = design_pursuer(PROB4, method="sqp", qp_solver="daqp", starts=2, workers=2,
                         hops=4, hop_alpha=0.5, hop_share=True, seed=1)
    starts = res.extras["starts"]
    assert res.verification.feasible and len(starts) == 2
    assert all(isinstance(s["adopted"], int) and 0 <= s["adopted"] <= s["hops"] + 1
               for s in starts)
    assert res.objective <= min(s["objective"] for s in starts) * (1 + 1e-12)
    ind = design_pursuer(PROB4, method="sqp", qp_solver="daqp", starts=2, workers=2,
                         hops=4, hop_alpha=0.5, seed=1)
    assert all("adopted" not in s for s in ind.extras["starts"])
    for bad in ({"workers": 1}, {"starts": 1}, {"hops": 0}):
        kw = {"starts": 2, "workers": 2, "hops": 2, **bad}
        with pytest.raises(mt.InvalidOptionError, match="hop_share shares the incumbent"):
            design_pursuer(PROB4, method="sqp", qp_solver="daqp", hop_share=True, **kw)
    with pytest.raises(mt.InvalidOptionError, match="hop_share must be True, False or 'merge'"):
        design_pursuer(PROB4, method="sqp", qp_solver="daqp", starts=2, workers=2, hops=2,
                       hop_share="yes")
    assert main(["design", "--graph", "grid:3x3", "--method", "sqp", "--qp-solver", "daqp",
                 "--starts", "2", "--workers", "2", "--hops", "2", "--hop-share"]) == 0
    assert "solve(s) from the shared incumbent" in capsys.readouterr().out
    assert main(["design", "--graph", "grid:3x3", "--hops", "2", "--hop-share"]) == 2
    assert "hop_share shares the incumbent" in capsys.readouterr().err


def test_share_in_the_bench_plan_label_and_csv(tmp_path):
    """``*W/share`` in a plan: the configuration's share flag, its label, a CSV column that
    reads back (older CSVs without it: not shared); a malformed one is an error."""
    from bench_helpers import drop_column
    from meetingtime.bench.hopping import _plan, load_rows, summarise, write_report

    plan = _plan("sqp/daqp*2/share:1+0.5/15,sqp/daqp*2:1+0.5/15")
    assert [(c[7], c[8]) for c in plan] == [(2, True), (2, False)]
    for bad in ("sqp/daqp*2/shared:1", "sqp/daqp*1/share:1", "sqp/daqp*2/:1"):
        with pytest.raises(Exception, match="a configuration looks like"):
            _plan(bad)
    row = {"grid": "g", "method": "sqp", "qp_solver": "daqp", "alpha": 1.0, "index": 0,
           "status": "ok", "feasible": True, "objective": 10.0, "seconds": 10.0, "hops": 3,
           "radius": None, "intensify": None, "trajectory": "2.0:10.0", "cut": 0,
           "workers": 2}
    rows = [{**row, "share": True, "adopted": 2}, {**row, "trajectory": "4.0:10.0"}]
    _, summ = summarise(rows)
    assert [(s["share"], s["ert_seconds"]) for s in summ] == [(True, 2.0), (False, 4.0)]
    write_report(rows, tmp_path, n_runs=1, workers=1)
    text = (tmp_path / "hopping.md").read_text()
    assert ("| sqp (daqp) x 2 runs at once sharing their incumbent (workers=2, hop_share) "
            "restarts | 1 |") in text
    assert "| sqp (daqp) x 2 independent runs at once (workers=2) restarts | 1 |" in text
    assert [r["share"] for r in load_rows(tmp_path / "hopping.csv")] == [True, False]
    drop_column(tmp_path / "hopping.csv", tmp_path / "old.csv", "share")  # an older CSV
    assert [r["share"] for r in load_rows(tmp_path / "old.csv")] == [False, False]
