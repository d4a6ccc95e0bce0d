"""Relinking local minima patch by patch (solvers.relink, design_pursuer(hop_relink=...),
meetingtime bench relink)."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from meetingtime.solvers import design_pursuer
from meetingtime.solvers.problems import build_problem
from meetingtime.solvers.relink import difference_patches, direction_field, relink, transplant

from meetingtime import InvalidOptionError
from meetingtime.cli import main

PROB = build_problem("grid:4x4", "rw")


def _minimum(seed: int):
    return design_pursuer(PROB, method="sqp", qp_solver="daqp", x0=PROB.random_feasible(seed))


def test_patches_are_the_components_of_the_changed_rows():
    """Rows 0 and 15 (opposite corners of the 4 x 4 grid) changed: two patches of one node
    each without growing, each corner and its two neighbours grown by one step; equal
    chains have none; a small change below ``tol`` is none."""
    A = PROB.to_matrix(PROB.random_feasible(0))
    B = A.copy()
    for u in (0, 15):
        nb = np.flatnonzero(PROB.adjacency[u])
        B[u, nb] = B[u, nb][::-1]  # the row's weights reversed over its neighbours
    assert np.abs(A[[0, 15]] - B[[0, 15]]).sum() > 0.1
    got = difference_patches(PROB, A, B, grow=0)
    assert sorted(map(list, got)) == [[0], [15]]
    grown = difference_patches(PROB, A, B, grow=1)
    assert sorted(map(list, grown)) == [[0, 1, 4], [11, 14, 15]]
    assert difference_patches(PROB, A, A) == []
    C = A.copy()
    C[5, 5] += 0.01
    C[5, 6] -= 0.01
    assert difference_patches(PROB, A, C, tol=0.05) == []
    with pytest.raises(InvalidOptionError):
        difference_patches(PROB, A, B[:3], grow=0)


def test_a_transplant_is_feasible_and_keeps_the_chain_off_the_patch():
    A, B = _minimum(0).P, _minimum(1).P
    S = difference_patches(PROB, A, B)[0]
    x = transplant(PROB, A, B, S)
    ver = PROB.verify(PROB.to_matrix(x))
    assert ver.feasible
    assert np.allclose(PROB.to_matrix(transplant(PROB, A, A, S)), A, atol=1e-10)


def test_relink_keeps_a_lower_minimum_only_and_records_every_transplant():
    """From the higher of two 4 x 4 minima, relinking with the lower one ends no higher
    than the lower (its patches moved in, one by one, each solved); from the lower one it
    never ends higher than it started; one record per patch."""
    r0, r1 = _minimum(0), _minimum(1)  # 17.900 and 17.366
    hi, lo = (r0, r1) if r0.objective > r1.objective else (r1, r0)
    assert hi.objective > lo.objective * (1 + 1e-6)

    def local(x, limit, **cut):
        return design_pursuer(PROB, method="sqp", qp_solver="daqp", x0=x)

    n_patches = len(difference_patches(PROB, hi.P, lo.P))
    up = relink(PROB, local, hi, [lo])
    rec = up.extras["relink"]
    assert rec["tried"] == n_patches == len(rec["history"]) >= 1
    assert up.objective <= hi.objective
    assert up.verification.feasible
    assert np.isclose(PROB.verify(up.P).objective, up.objective)
    bests = [h["best"] for h in rec["history"]]
    assert bests == sorted(bests, reverse=True) and bests[0] <= hi.objective
    for h in rec["history"]:
        if h["accepted"]:
            assert h["best"] == h["objective"]
    # (on 4 x 4 the two minima differ everywhere: one patch, the whole grid, so its
    # transplant is the lower minimum itself)
    assert rec["accepted"] == 1 and up.objective == pytest.approx(lo.objective, rel=1e-9)
    down = relink(PROB, local, lo, [hi])
    assert down.objective <= lo.objective


def test_relink_stops_at_its_time_limit_and_passes_the_cutoff():
    A, B = _minimum(0), _minimum(3)
    seen = []

    def local(x, limit, **cut):
        seen.append(cut)
        return design_pursuer(PROB, method="sqp", qp_solver="daqp", x0=x)

    assert relink(PROB, local, A, [B], time_limit=0.0).extras["relink"]["tried"] == 0
    relink(PROB, local, A, [B], cutoff=(1e-3, 1e-2))
    assert seen
    for c in seen:  # (relative to the chain relinked so far: never above A's)
        f_max, kappa = c["cutoff"]
        assert kappa == 1e-2 and f_max <= A.objective * (1 + 1e-3) * (1 + 1e-12)


def test_direction_field_is_the_rowwise_argmax():
    P = np.array([[0.2, 0.8], [0.5, 0.5]])
    assert direction_field(P).tolist() == [1, 0]


def test_design_pursuer_relinks_the_ends_of_its_starts():
    res = design_pursuer(PROB, method="sqp", qp_solver="daqp", starts=3, hops=10**6,
                         hop_alpha=0.3, time_limit=4.0, hop_relink=0.25)
    rec = res.extras["relink"]
    assert 0 < rec["began"] <= 4.0 and rec["seconds"] >= 0
    assert res.verification.feasible
    ends = [s["objective"] for s in res.extras["starts"]]
    assert res.objective <= min(ends) + 1e-12
    for bad in (1.0, -0.1, True, "x"):
        with pytest.raises(InvalidOptionError, match="hop_relink"):
            design_pursuer(PROB, method="sqp", qp_solver="daqp", starts=2, hop_relink=bad)
    with pytest.raises(InvalidOptionError, match="starts >= 2"):
        design_pursuer(PROB, method="sqp", qp_solver="daqp", hop_relink=0.1)


def test_bench_relink_report_and_errors(tmp_path, capsys):
    """The report's rows are the patches of the pair, each solved; the additivity table sums
    their changes; ``--from-csv`` rewrites it; a chain of another graph is exit 2."""
    from meetingtime.bench.relink import load_rows, relink_rows, write_report

    from meetingtime.io import save_chain

    a, b = _minimum(0), _minimum(3)
    save_chain(tmp_path / "a.csv", a.P)
    save_chain(tmp_path / "b.csv", b.P)
    rows = relink_rows("grid:4x4", "rw", str(tmp_path / "a.csv"), [str(tmp_path / "b.csv")],
                       method="sqp", qp_solver="daqp", tol=1e-8, progress=False,
                       save_lower=tmp_path / "chains")
    assert len(rows) == len(difference_patches(PROB, a.P, b.P)) >= 1
    for r in rows:
        assert r["feasible"] and r["F_chain"] == pytest.approx(a.objective)
        assert r["change"] == pytest.approx((r["objective"] - a.objective) / a.objective)
        if r["saved"]:
            P = np.loadtxt(tmp_path / "chains" / r["saved"], delimiter=",")
            assert PROB.verify(P).objective == pytest.approx(r["objective"], rel=1e-9)
    write_report(rows, tmp_path / "out")
    text = (tmp_path / "out" / "relink.md").read_text()
    assert "## Additivity" in text and "`a.csv` | `b.csv` |" in text
    write_report(load_rows(tmp_path / "out" / "relink.csv"), tmp_path / "again")
    assert (tmp_path / "again" / "relink.md").read_text() == text
    big = build_problem("grid:5x5", "rw")
    save_chain(tmp_path / "c.csv", big.to_matrix(big.random_feasible(0)))
    code = main(["bench", "relink", "--graph", "grid:4x4", "--chain", str(tmp_path / "c.csv"),
                 "--others", str(tmp_path / "b.csv"), "--out", str(tmp_path / "x")])
    assert code == 2 and "not a chain of grid:4x4" in capsys.readouterr().err


def test_the_bench_plan_takes_a_relink_share_and_labels_it():
    """``method&F`` in a plan entry is ``hop_relink=F`` (W >= 2 runs); the CSV's method
    cell keeps it, the label names it, and a real short run records the relinking."""
    import argparse

    from meetingtime.bench.hopping import _label, _plan, patterns_of, relink_of, run_hopping

    assert relink_of("sqp-lbfgs@annuli&0.1") == ("sqp-lbfgs@annuli", 0.1)
    assert relink_of("sqp") == ("sqp", 0.0)
    assert patterns_of("sqp-lbfgs@annuli&0.1") == ("sqp-lbfgs", "annuli")
    for bad in ("sqp&0", "sqp&1", "sqp&x"):
        with pytest.raises(InvalidOptionError, match="relinking"):
            relink_of(bad)
    plan = _plan("sqp&0.25/daqp*2:0.3")
    assert plan[0][0] == "sqp&0.25" and plan[0][7] == 2
    with pytest.raises(argparse.ArgumentTypeError, match="W >= 2"):
        _plan("sqp&0.25/daqp:0.3")
    s = {"method": "sqp&0.25", "qp_solver": "daqp", "alpha": 0.3, "radius": None,
         "workers": 2}
    assert _label(s).endswith("the last 25 % of the budget relinking the runs' ends "
                              "(hop_relink=0.25)")
    got = run_hopping((4,), n_runs=1, budget={4: 3.0}, progress=False,
                      plan=_plan("sqp&0.25/daqp*2:0.3"))
    assert got[0]["status"] == "ok" and got[0]["method"] == "sqp&0.25" and got[0]["feasible"]
    lower, tried = map(int, got[0]["relinked"].split("/"))
    assert 0 <= lower <= tried
    sizes = [int(v) for v in got[0]["relink_patches"].split("|") if v]
    assert len(sizes) == tried and all(1 <= v <= 16 for v in sizes)


def test_a_merged_adoption_relinks_the_incumbent_into_the_shared_minimum():
    """``share_merge``: the hop that adopts the store's lower minimum (17.366) records
    ``merged`` (the transplants from the run's own incumbent, 17.900, that lowered it),
    the result is no higher than the store's, and what the store holds is the result."""
    import threading

    from meetingtime.solvers.hopping import SharedIncumbent, basin_hopping

    lo = _minimum(1)
    share = SharedIncumbent({}, threading.Lock())
    assert share.offer(lo.objective, PROB.from_matrix(lo.P))

    def local(x, limit, **cut):
        return design_pursuer(PROB, method="sqp", qp_solver="daqp", x0=x)

    res = basin_hopping(PROB, local, PROB.random_feasible(0), hops=1, alpha=0.5, seed=0,
                        share=share, share_merge=True)
    hist = res.extras["hopping"]["history"]
    assert hist[0]["objective"] == pytest.approx(17.900367, rel=1e-6)
    assert hist[1].get("adopted") and isinstance(hist[1]["merged"], int)
    assert res.extras["hopping"]["merged"] == hist[1]["merged"]
    # the merge's record is not the ends' relinking (extras["relink"], hop_relink, with
    # "began"): a merged best once crashed the bench's row
    assert "relink" not in res.extras
    assert res.extras["merge"]["accepted"] == hist[1]["merged"]
    assert res.objective <= lo.objective * (1 + 1e-12)
    assert share.objective() == pytest.approx(res.objective, rel=1e-12)
    plain = basin_hopping(PROB, local, PROB.random_feasible(0), hops=1, alpha=0.5, seed=0,
                          share=SharedIncumbent({}, threading.Lock()))
    assert "merged" not in plain.extras["hopping"]


def test_hop_share_merge_in_the_api_cli_and_plan():
    from meetingtime.bench.hopping import _label, _plan, _share

    res = design_pursuer(PROB, method="sqp", qp_solver="daqp", starts=2, workers=2, hops=4,
                         hop_alpha=0.5, hop_share="merge", seed=1)
    assert res.verification.feasible
    assert all(isinstance(s["merged"], int) for s in res.extras["starts"])
    assert main(["design", "--graph", "grid:3x3", "--method", "sqp", "--qp-solver", "daqp",
                 "--starts", "2", "--workers", "2", "--hops", "2", "--hop-share",
                 "merge"]) == 0
    assert _plan("sqp/daqp*2/merge:0.5")[0][8] == "merge"
    assert _share("merge") == "merge" and _share("True") is True and _share("") is False
    s = {"method": "sqp", "qp_solver": "daqp", "alpha": 0.5, "radius": None, "workers": 2,
         "share": "merge"}
    assert "an adopted chain relinked with the run's own" in _label(s)


def test_bench_relink_moves_given_regions_compares_fields_and_bounds_each_solve(tmp_path,
                                                                              capsys):
    """``--regions``: one row per ball or rectangle of the other chain, its nodes counted by
    graph distance and by rows and columns; the ends compared by direction field
    (recomputed from a saved end); ``--time-limit`` reaches the solve; no additivity table
    (regions may overlap); bad regions are clear errors."""
    from meetingtime.bench.relink import load_rows, parse_regions, relink_rows, write_report

    from meetingtime.io import save_chain

    a, b = _minimum(0), _minimum(3)
    for name, res in (("a.csv", a), ("b.csv", b)):
        save_chain(tmp_path / name, res.P)
    regions = parse_regions("1,1:1;0-1,1-3;3,0:2")
    assert regions == (("ball", 1, 1, 1), ("rect", 0, 1, 1, 3), ("ball", 3, 0, 2))
    rows = relink_rows("grid:4x4", "rw", str(tmp_path / "a.csv"), [str(tmp_path / "b.csv")],
                       method="sqp", qp_solver="daqp", tol=1e-8, progress=False,
                       regions=regions, fields=[str(tmp_path / "a.csv"),
                                                str(tmp_path / "b.csv")],
                       save_lower=tmp_path / "chains")
    # a ball of radius 1: the node and its 4 neighbours; radius 2 from a corner: 6 nodes
    assert [(r["region"], r["size"], r["rows"], r["cols"]) for r in rows] == [
        ("1,1:1", 5, "0-2", "0-2"), ("0-1,1-3", 6, "0-1", "1-3"), ("3,0:2", 6, "1-3", "0-2")]
    da, db = direction_field(a.P), direction_field(b.P)
    assert any(r["saved"] for r in rows)  # (a lower end to recompute the fields from)
    for r in rows:
        assert r["feasible"] and set(r["fields"].split(";")[0].split(":")[:1]) == {"a.csv"}
        if r["saved"]:
            P = np.loadtxt(tmp_path / "chains" / r["saved"], delimiter=",")
            d = direction_field(P)
            assert r["fields"] == f"a.csv:{int((d != da).sum())};b.csv:{int((d != db).sum())}"
    write_report(rows, tmp_path / "out")
    text = (tmp_path / "out" / "relink.md").read_text()
    assert "(`1,1:1`)" in text and "## Additivity" not in text and "`a.csv` " in text
    write_report(load_rows(tmp_path / "out" / "relink.csv"), tmp_path / "again")
    assert (tmp_path / "again" / "relink.md").read_text() == text
    slow = relink_rows("grid:4x4", "rw", str(tmp_path / "a.csv"), [str(tmp_path / "b.csv")],
                       method="sqp", qp_solver="daqp", tol=1e-12, progress=False,
                       regions=regions[:1], time_limit=1e-9)
    assert slow[0]["status"] == "time_limit"
    for bad, message in (("1,1", "neither"), ("2-1,0-3", "empty range"),
                         ("4,0:1", "off the 4 x 4 grid"), (";", "at least one")):
        code = main(["bench", "relink", "--graph", "grid:4x4", "--chain",
                     str(tmp_path / "a.csv"), "--others", str(tmp_path / "b.csv"),
                     "--regions", *bad.split(" "), "--out", str(tmp_path / "x")])
        assert code == 2 and message in capsys.readouterr().err


@settings(max_examples=60, deadline=None)
@given(st.lists(st.integers(0, 11), min_size=1, max_size=12).flatmap(
    lambda f: st.just([min(v, len(f) - 1) for v in f])))
def test_field_cycles_reads_the_map_of_most_likely_successors(f):
    """For any map ``f`` of the nodes into themselves, a chain whose most likely successor
    is ``f(u)`` has the cycles networkx finds in the graph ``u -> f(u)``; the other nodes are
    off the cycles, and the sources are the nodes outside the image of ``f``."""
    import networkx as nx
    from meetingtime.solvers.relink import field_cycles

    n = len(f)
    P = np.full((n, n), 0.2 / n)
    P[np.arange(n), f] += 0.8
    G = nx.DiGraph([(u, v) for u, v in enumerate(f)])
    lengths = sorted(len(c) for c in nx.simple_cycles(G))
    got = field_cycles(P)
    assert got["cycles"] == lengths
    assert got["off"] == n - sum(lengths)
    assert got["sources"] == n - len(set(f))


def test_bench_fields_reports_cycles_and_the_nodes_differing_from_a_library(tmp_path, capsys):
    """``bench fields``: the folded start on the 8 x 8 grid is a permutation of two
    cycles (a test of ``solvers.patterns`` says so independently), differs from
    itself nowhere and from the first chain where their fields differ; a chain of the
    wrong size is a clear error."""
    from meetingtime.bench.fields import field_rows
    from meetingtime.solvers.patterns import annuli_start, folded_start

    prob = build_problem("grid:8x8", "rw")
    a, b = tmp_path / "folded.csv", tmp_path / "annuli.csv"
    np.savetxt(a, prob.to_matrix(folded_start(prob, (2, 2))), delimiter=",")
    np.savetxt(b, prob.to_matrix(annuli_start(prob, (3, 1))), delimiter=",")
    assert main(["bench", "fields", "--graph", "grid:8x8", "--chains", f"{a},{b}",
                 "--patterns", "folded", "--out", str(tmp_path / "out")]) == 0
    rows = field_rows("grid:8x8", "rw", [str(a), str(b)], "folded")
    d = int((direction_field(np.loadtxt(a, delimiter=",")) !=
             direction_field(np.loadtxt(b, delimiter=","))).sum())
    assert rows[0]["cycles"] == "28 36" and rows[0]["off"] == 0 and rows[0]["differs"] == 0
    assert rows[0]["library"] == "folded:2-2:0" and rows[1]["differs"] == d > 0
    assert rows[1]["library"] == f"folded:2-2:{d}"
    assert rows[0]["pairwise"] == f"0 {d}" and rows[1]["pairwise"] == f"{d} 0"
    assert rows[0]["objective"] == pytest.approx(prob.objective(prob.from_matrix(
        np.loadtxt(a, delimiter=","))), rel=1e-12)
    text = (tmp_path / "out" / "fields.md").read_text()
    assert "| 28 36 | 0 | 0 | 0 | 0 |" in text and "differs from `folded:2-2`" in text
    np.savetxt(tmp_path / "small.csv", np.eye(4), delimiter=",")
    assert main(["bench", "fields", "--graph", "grid:8x8", "--chains",
                 str(tmp_path / "small.csv"), "--out", str(tmp_path / "x")]) == 2
    assert "not a chain of grid:8x8" in capsys.readouterr().err
