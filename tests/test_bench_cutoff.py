"""The end game of a local SQP solve and the cutoff rule (bench.cutoff)."""

from __future__ import annotations

import itertools

import numpy as np
import pytest
from meetingtime.bench import cutoff as bc

from meetingtime.cli import main


def row(index: int, F: float, seconds: float, traj: list[tuple[float, float, float]],
        grid: str = "4x4") -> dict:
    return {"grid": grid, "part": 0, "index": index, "status": "ok", "objective": F,
            "kkt": 1e-9, "feasible": True, "seconds": seconds, "iterations": len(traj),
            "trajectory": ";".join(f"{t}:{f}:{r}" for t, f, r in traj),
            "wall_seconds": seconds + 1, "error": ""}


# start 0 ends at 10 (the lowest: F_inc), 10.04 (0.4 % above) at residual 2e-3 (at 1 s of
# 2 s); start 1 ends at 11, its objective 11.33 (3 % above) at the first iterate with
# residual <= 1e-2 (at 1 s of 4 s), 11.011 (0.1 %) at 5e-3 (2 s)
ROWS = [row(0, 10.0, 2.0, [(0.5, 12.0, 5e-2), (1.0, 10.04, 2e-3), (2.0, 10.0, 1e-9)]),
        row(1, 11.0, 4.0, [(0.5, 15.0, 2e-1), (1.0, 11.33, 1e-2), (2.0, 11.011, 5e-3),
                           (4.0, 11.0, 1e-9)])]


def test_cut_points_gaps_and_savings_by_hand():
    assert bc.cut_point(ROWS[1], 10.0, 0.01, 1e-2) == 1.0    # 11.33 > 10.1 at r = 1e-2
    assert bc.cut_point(ROWS[1], 11.2, 0.02, 1e-2) is None   # 11.33 < 11.424
    assert bc.cut_point(ROWS[1], 10.0, 0.01, 3e-3) == 4.0    # r <= 3e-3 only at 11.0
    assert bc.cut_point(ROWS[0], 10.0, 0.01, 1e-2) is None   # never above 10.1 below 1e-2
    summ = {s["kappa"]: s for s in bc.summarise(ROWS)}
    s = summ[1e-2]
    assert s["f_inc"] == 10.0 and s["starts"] == 2 and s["mean_seconds"] == 3.0
    # end game: start 0 from 1 s of 2 (50 %), start 1 from 1 s of 4 (75 %)
    assert s["share"] == pytest.approx(0.625)
    # worst gaps: start 0 0.4 %, start 1 3 %
    assert s["gap_worst"] == pytest.approx(0.03)
    assert s["gap_median"] == pytest.approx((0.004 + 0.03) / 2)
    assert s["gap_near"] == pytest.approx(0.004)  # (start 1 ends 10 % above F_inc)
    assert s["unsafe_0.005"] == 1 and s["unsafe_0.01"] == 1 and s["unsafe_0.02"] == 1
    assert summ[3e-3]["unsafe_0.005"] == 0  # (at r <= 3e-3: 0.4 % and 0.1 %)
    # start 1 cut at 1 s (3 s of the 6 s saved) for every δ; start 0 never
    assert s["saved_0.01"] == pytest.approx(0.5)
    t = summ[1e-3]  # residual <= 1e-3 only at the minima: no end game, no gap, no cut
    assert t["share"] == 0.0 and t["gap_worst"] == 0.0 and t["saved_0.01"] == 0.0
    below = bc.summarise(ROWS, best={"4x4": 9.0})[0]
    assert below["f_inc"] == 9.0 and below["gap_near"] != below["gap_near"]  # (none: nan)


def test_report_csv_round_trip_cli_and_real_jobs(tmp_path):
    bc.write_report(ROWS, tmp_path, n_starts=2, workers=1)
    text = (tmp_path / "cutoff.md").read_text()
    assert ("| 4x4 | 10.000000 | 2 | 3.00 | 0.01 | 62 % | 1.7e-02 | 3.0e-02 | 4.0e-03 | 1 | "
            "50 % |") in text
    back = bc.load_rows(tmp_path / "cutoff.csv")
    assert [bc.trajectory(r) for r in back] == [bc.trajectory(r) for r in ROWS]
    out = tmp_path / "again"
    assert main(["bench", "cutoff", "--from-csv", str(tmp_path / "cutoff.csv"),
                 "--out", str(out)]) == 0
    assert (out / "cutoff.md").read_text().count("| 4x4 |") == len(bc.KAPPAS)
    assert main(["bench", "cutoff", "--from-csv", str(tmp_path / "none.csv")]) == 2
    # a real job: every iterate recorded, the objective non-increasing, the last iterate
    # the minimum with the result's residual
    starts = bc._job(4, 0, 2, 3)["starts"]
    assert [s["index"] for s in starts] == [0, 2]
    for s in starts:
        traj = bc.trajectory(s)
        assert s["feasible"] and len(traj) == s["iterations"] - 1
        fs = [f for _, f, _ in traj]
        assert all(b <= a * (1 + 1e-14) for a, b in itertools.pairwise(fs))
        assert traj[-1][1] == pytest.approx(s["objective"], rel=1e-9)
        assert traj[-1][2] == pytest.approx(s["kkt"], rel=1e-3)


def test_hops_from_a_chain_start_near_it_and_report_the_finer_levels(tmp_path):
    """``--from-chain``: start ``s`` is the ball hop of the chain with the draws of
    ``default_rng(s)`` (the same move basin hopping makes), solved by SQP-L-BFGS; the
    report has a row per level of ``KAPPAS_HOPS`` with F_inc the chain's objective, and
    names the chain and the move; a chain of another shape is an error."""
    import numpy as np
    from meetingtime.solvers import design_pursuer
    from meetingtime.solvers.hopping import BallPerturbation
    from meetingtime.solvers.problems import build_problem

    import meetingtime as mt

    prob = build_problem("grid:4x4", "rw")
    best = design_pursuer(prob, method="sqp", qp_solver="daqp", seed=0)
    chain = tmp_path / "chain.csv"
    np.savetxt(chain, best.P, delimiter=",")
    hops = {"chain": str(chain), "radius": 1, "alpha": 0.02, "method": "sqp-lbfgs",
            "qp_solver": "piqp", "objective": best.objective}
    x = prob.from_matrix(np.loadtxt(chain, delimiter=","))
    start = bc._starts(prob, 2, hops)
    want = BallPerturbation(prob, 0.02, 1, np.random.default_rng(1))(x)
    assert np.array_equal(start(1), want) and not np.allclose(want, x)
    rows = bc.run_cutoff(sides=(4,), n_starts=2, workers=1, progress=False, hops=hops)
    assert [r["index"] for r in rows] == [0, 1] and all(r["feasible"] for r in rows)
    bc.write_report(rows, tmp_path, n_starts=2, workers=1, hops=hops)
    text = (tmp_path / "cutoff.md").read_text()
    assert text.count("| 4x4 |") == len(bc.KAPPAS_HOPS)
    assert "ball hops (radius 1" in text and str(chain) in text
    f_inc = min(best.objective, *(r["objective"] for r in rows))
    assert "unsafe δ=1e-05" in text and f"| 4x4 | {f_inc:.6f} | 2 |" in text
    bad = tmp_path / "bad.csv"
    np.savetxt(bad, np.ones((3, 3)) / 3, delimiter=",")
    with pytest.raises(mt.InvalidOptionError, match="from-chain"):
        bc._hops(bc.argparse.Namespace(from_chain=bad, hop_alpha=0.02, hop_radius=1,
                                       method="sqp-lbfgs", qp_solver="piqp"))
    assert main(["bench", "cutoff", "--from-chain", str(bad), "--out", str(tmp_path)]) == 2
    for missing in (tmp_path / "none.csv", tmp_path / "chain.txt"):  # (a clear error)
        assert main(["bench", "cutoff", "--from-chain", str(missing),
                     "--out", str(tmp_path)]) == 2


def test_hop_inner_makes_the_starts_partial_ball_redraws(tmp_path):
    from meetingtime.solvers.hopping import BallPerturbation
    from meetingtime.solvers.problems import build_problem

    import meetingtime as mt

    prob = build_problem("grid:4x4", "rw")
    x = prob.random_feasible(2)
    chain = tmp_path / "chain.csv"
    np.savetxt(chain, prob.to_matrix(x), delimiter=",")
    args = bc.argparse.Namespace(from_chain=chain, hop_alpha=0.02, hop_radius=1,
                                 hop_inner=0.3, method="sqp-lbfgs", qp_solver="piqp",
                                 out=tmp_path)
    hops = bc._hops(args)
    assert hops["inner"] == 0.3
    x = prob.from_matrix(np.loadtxt(chain, delimiter=","))
    want = BallPerturbation(prob, 0.02, 1, np.random.default_rng(1), inner=0.3)(x)
    full = BallPerturbation(prob, 0.02, 1, np.random.default_rng(1))(x)
    got = bc._starts(prob, 2, hops)(1)
    assert np.array_equal(got, want) and not np.allclose(got, full)
    assert "redrawn with weight β = 0.3" in bc._header(2, hops)
    assert "redrawn" not in bc._header(2, {**hops, "inner": 1.0})
    for bad in (0.0, 2.0):
        with pytest.raises(mt.InvalidOptionError, match="inner weight"):
            bc._hops(bc.argparse.Namespace(**{**vars(args), "hop_inner": bad}))


def test_save_lower_keeps_the_chains_of_the_hops_that_end_below_the_chain(tmp_path):
    """``--save-lower``: every hop that ends lower than the chain it hops from has its end
    chain written and named in its row and the report, and the file is that minimum (the
    core evaluator's objective of it is the row's); a hop that does not end lower keeps
    none; without ``--from-chain`` the option is an error."""
    import types

    import numpy as np
    from meetingtime.solvers.problems import build_problem

    import meetingtime as mt

    prob = build_problem("grid:4x4", "rw")
    P0 = prob.to_matrix(prob.random_feasible(3))  # (far from any minimum)
    f0 = prob.verify(P0).objective
    hops = {"chain": "start.csv", "radius": 1, "alpha": 0.02, "method": "sqp-lbfgs",
            "qp_solver": "piqp", "objective": f0, "save": str(tmp_path / "chains")}
    np.savetxt(tmp_path / "start.csv", P0, delimiter=",")
    hops["chain"] = str(tmp_path / "start.csv")
    rows = bc.run_cutoff(sides=(4,), n_starts=2, workers=1, progress=False, hops=hops)
    assert all(r["objective"] < f0 for r in rows)
    for r in rows:
        assert r["chain"] == f"4x4_hop{r['index']}.csv"
        P = np.loadtxt(tmp_path / "chains" / r["chain"], delimiter=",")
        check = prob.verify(P)
        assert check.feasible and check.objective == pytest.approx(r["objective"], rel=1e-12)
    bc.write_report(rows, tmp_path, n_starts=2, workers=1, hops=hops)
    text = (tmp_path / "cutoff.md").read_text()
    assert all(f"`chains/4x4_hop{i}.csv`" in text for i in (0, 1))
    above = types.SimpleNamespace(objective=f0 * (1 + 1e-12), P=P0)
    assert bc._save_lower(hops, 4, 7, above, True) == ""
    assert not (tmp_path / "chains" / "4x4_hop7.csv").exists()
    with pytest.raises(mt.InvalidOptionError, match="from-chain"):
        bc._hops(bc.argparse.Namespace(from_chain=None, save_lower=True))
    assert main(["bench", "cutoff", "--save-lower", "--out", str(tmp_path)]) == 2


def test_replayed_hop_cutoffs_by_hand():
    """``replay``: the SQP's own cut test on the recorded iterates (the last one ends the
    solve); ``replay_rules``: solves cut, improvements kept and lost, time saved."""
    from meetingtime.solvers.cutoff import check_cutoff

    slow = row(2, 9.0, 6.0, [(1, 20, 1), (2, 16, 1), (3, 14, 1), (4, 13, 1), (5, 12.5, 1),
                             (6, 9.0, 1e-9)])
    assert bc.replay(ROWS[1], 10.5, check_cutoff((0, 1e-2))) == 1.0  # 11.33 at r = 1e-2
    assert bc.replay(ROWS[0], 10.5, check_cutoff((0, 1e-2))) is None  # 10.04 < 10.5
    assert bc.replay(ROWS[0], 10.5, check_cutoff((0, 1e-1))) == 0.5  # 12 at r = 5e-2
    # trend: at 5 s the last three decreases were 2, 1, 0.5: 12.5 - 1 x 2 > 10, 12.5 - 2 x 2 not
    assert bc.replay(slow, 10.0, check_cutoff((0, np.inf, 1))) == 5.0
    assert bc.replay(slow, 10.0, check_cutoff((0, np.inf, 2))) is None
    assert bc.replay(ROWS[1], 10.0, check_cutoff((0, np.inf, 1))) is None  # (4 iterates)
    rules = (check_cutoff((0, 1e-2)), check_cutoff((0, 1e-1)))
    a, b = bc.replay_rules([ROWS[0], ROWS[1]], 10.5, rules)
    assert (a["cut"], a["improvements"], a["kept"], a["lost"]) == (1, 1, 1, [])
    assert a["saved"] == pytest.approx(3 / 6)
    assert (b["cut"], b["kept"], b["lost"]) == (2, 0, [10.0])
    assert b["saved"] == pytest.approx((1.5 + 3) / 6)


@pytest.mark.parametrize("rule", [(0.0, 1e-2), (0.0, np.inf, 2.0)])
def test_replay_cuts_where_the_sqp_itself_cuts(rule):
    """The oracle is the solver: SQP run again from the same start with the rule's
    cutoff stops at the iterate (the same objective) where ``replay`` says."""
    from meetingtime.solvers import sqp
    from meetingtime.solvers.cutoff import check_cutoff, cutoff_thresholds, cutoff_tiers
    from meetingtime.solvers.problems import build_problem

    rule = check_cutoff(rule)
    rec = bc._job(5, 0, 1, 1)["starts"][0]  # (random start 0, SQP with daqp, 1e-8)
    r = {**rec, "grid": "5x5", "status": "ok"}
    f_inc = r["objective"] * (1 - 1e-3)  # below its minimum: cut somewhere
    t = bc.replay(r, f_inc, rule)
    assert t is not None
    f_cut = next(f for s, f, _ in bc.trajectory(r) if s == t)
    prob = build_problem("grid:5x5", "rw")
    cut = sqp.solve(prob, prob.random_feasible(0), qp_solver="daqp", tol=1e-8,
                    cutoff=cutoff_thresholds(cutoff_tiers(rule)[0], f_inc))
    assert cut.status == "cutoff"
    assert cut.claimed_objective == pytest.approx(f_cut, rel=1e-12)


def test_the_rules_and_mixed_radii_arguments(tmp_path):
    assert bc._rules_arg("1e-4/1e-3;1e-5/1e-5 0/inf/5") == (
        ((1e-4, 1e-3), (1e-5, 1e-5)), (0.0, np.inf, 5.0))
    assert bc._radius_arg("4|2") == (4, 2) and bc._radius_arg("3") == 3
    for bad in (["--rules", "0/1e-3/polish"], ["--rules", "x"], ["--hop-radius", "a|2"]):
        with pytest.raises(SystemExit) as exc:
            main(["bench", "cutoff", *bad, "--out", str(tmp_path)])
        assert exc.value.code == 2


def test_aimed_hops_and_their_ends_compared_by_direction_field(tmp_path):
    """``--hop-centres``: hop ``s`` redraws the flows around the ``s``-th node in turn (the
    rows far from it keep the chain's to the small mixing weight, the rows at it do not);
    ``--fields``: each row counts the nodes where the end's most likely successor differs
    from each chain's (rechecked here from the saved end chains), and the report counts
    the hops that end in each field, per centre; the nodes must lie on the chain's grid."""
    import numpy as np
    from meetingtime.solvers.problems import build_problem

    import meetingtime as mt

    prob = build_problem("grid:4x4", "rw")
    P0 = prob.to_matrix(prob.random_feasible(5))
    chain, other = tmp_path / "start.csv", tmp_path / "other.csv"
    np.savetxt(chain, P0, delimiter=",")
    np.savetxt(other, prob.to_matrix(prob.random_feasible(6)), delimiter=",")
    args = bc.argparse.Namespace(from_chain=chain, hop_alpha=0.02, hop_radius=1,
                                 method="sqp-lbfgs", qp_solver="piqp", out=tmp_path,
                                 save_lower=True, hop_centres=((0, 0), (3, 3)),
                                 fields=[chain, other])
    hops = bc._hops(args)
    assert hops["centres"] == (0, 15)
    start = bc._starts(prob, 4, hops)
    dist = np.abs(np.subtract.outer(np.arange(16) // 4, np.arange(16) // 4)) + \
        np.abs(np.subtract.outer(np.arange(16) % 4, np.arange(16) % 4))
    for s, c in ((0, 0), (1, 15), (2, 0)):
        change = np.abs(prob.to_matrix(start(s)) - P0).sum(axis=1)
        assert change[dist[c] <= 1].max() > 0.2 > change[dist[c] >= 4].max()
    rows = bc.run_cutoff(sides=(4,), n_starts=4, workers=1, progress=False, hops=hops)
    assert [r["centre"] for r in rows] == ["0,0", "3,3", "0,0", "3,3"]
    for r in rows:
        assert r["chain"]  # (random start: every hop ends lower)
        end = np.loadtxt(tmp_path / "chains" / r["chain"], delimiter=",")
        want = {f.name: int((end.argmax(1) != np.loadtxt(f, delimiter=",").argmax(1)).sum())
                for f in (chain, other)}
        assert bc.field_counts(r) == want
    bc.write_report(rows, tmp_path, n_starts=4, workers=1, hops=hops)
    text = (tmp_path / "cutoff.md").read_text()
    assert "centred on the s-th of the nodes (row, col) 0,0; 3,3 in turn" in text
    cells = [f"{sum(bc.field_counts(r)[n] == 0 for r in rows)} of 4 | "
             f"{min(bc.field_counts(r)[n] for r in rows)}" for n in ("start.csv", "other.csv")]
    assert f"| all | {cells[0]} | {cells[1]} | " in text
    assert text.count("| centre ") == 2
    with pytest.raises(mt.InvalidOptionError, match="give the run's --fields"):
        bc.write_report(rows, tmp_path, n_starts=4, workers=1,
                        hops={**hops, "fields": [str(tmp_path / "third.csv")]})
    # two chains of the same file name in different folders keep distinct labels
    assert bc.field_names(["r/a/chains/x.csv", "r/b/chains/x.csv", "y.csv"]) == [
        "a/chains/x.csv", "b/chains/x.csv", "y.csv"]
    for bad in ({"hop_centres": ((0, 4),)}, {"fields": [tmp_path / "none.csv"]}):
        with pytest.raises(mt.InvalidOptionError):
            bc._hops(bc.argparse.Namespace(**{**vars(args), **bad}))
    with pytest.raises(mt.InvalidOptionError, match="from-chain"):
        bc._hops(bc.argparse.Namespace(from_chain=None, hop_centres=((0, 0),)))
    for bad in (["--hop-centres", "1"], ["--hop-centres", "a,b"], ["--hop-centres", "-1,0"]):
        with pytest.raises(SystemExit) as exc:
            main(["bench", "cutoff", *bad, "--out", str(tmp_path)])
        assert exc.value.code == 2
