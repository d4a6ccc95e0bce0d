"""``meetingtime figures``: every output produced, the classifier gives the paper's answers,
the lemma checks hold (not the pixels)."""

from __future__ import annotations

import json
import re
from pathlib import Path

import numpy as np
import pytest
from meetingtime.paper_figures import classify_chain, is_tour, make_all

from meetingtime import errors as mt_errors
from meetingtime import graphs

README = Path(__file__).parents[1] / "paper_figures" / "README.md"


@pytest.fixture(scope="module")
def outputs(tmp_path_factory):
    out = tmp_path_factory.mktemp("figures")
    return out, make_all(out, large_side=4, budget="quick", progress=False)


def test_every_output_is_produced_and_indexed(outputs):
    out, res = outputs
    for f in res["index"]:
        p = out / f
        assert p.exists() and p.stat().st_size > 200, f
    stems = {Path(f).name for f in res["index"]}
    for want in ("fig1_two_node.png", "fig1_two_node.pdf", "table1_ring.md", "table1_ring.tex",
                 "table2_complete.md", "table2_complete.tex", "fig2_grid_rw.pdf",
                 "fig3_grid_entropy.png", "fig4_grid_fast.pdf", "capture_grid3x3.png",
                 "certificates_paper.pdf", "grid20x20_rw_best_known.pdf",
                 "fig1_two_node.tex"):
        assert want in stems
    # the committed index names every output of the default run (6 x 6 instead of 4 x 4)
    text = README.read_text()
    for f in stems:
        assert f.replace("4x4", "6x6") in text, f"{f} missing from paper_figures/README.md"


def test_tables_give_the_papers_answers(outputs):
    _, res = outputs
    rows = [r for t in res["tables"].values() for r in t]
    assert len(rows) == 12
    for r in rows:
        assert r["agrees"], r
    by = {(r["graph"], r["n"], r["evader"]): r for r in rows}
    assert by[("ring", 5, "fast")]["derived"] == "stationary or P_e^T"
    assert by[("ring", 6, "fast")]["derived"] == "stationary"
    assert by[("ring", 6, "rw")]["derived"] == "Hamiltonian tour"
    assert by[("complete", 6, "entropy")]["derived"] == "arbitrary"
    # ring lemma, complete-graph lemma and the union bound, checked numerically
    checks = [c for r in rows for c in r["checks"]]
    assert any(c.startswith("ring lemma") for c in checks)
    assert sum(c.startswith("complete-graph lemma") for c in checks) == 4
    assert all(("holds" in c) or ("a global optimum" in c) for c in checks), checks
    for r in rows:
        if r["evader"] == "fast":
            assert r["objective"] == pytest.approx((r["n"] + 1) / 2, rel=1e-8)
        if r["graph"] == "complete" and r["evader"] != "fast":
            assert r["objective"] == pytest.approx(r["n"], rel=1e-10)
    md = (_ := outputs[0] / "table1_ring.md").read_text()
    assert re.search(r"\| 5 \| fast \| stationary or P_e\^T \|", md)


def test_grid_designs_beat_the_random_walk_and_fig1(outputs):
    out, res = outputs
    for ds in res["grids"].values():
        for d in ds:
            assert d["objective"] <= min(d["rw_pursuer"], d["stationary_pursuer"]) + 1e-9
    fast3 = next(d for d in res["grids"]["3"] if d["evader"] == "fast")
    # Fig. 4: against the fast evader the optimum is close to staying put
    assert fast3["objective"] > 0.95 * fast3["stationary_pursuer"]
    text = (out / "fig1_two_node.md").read_text()
    assert "| pursuer at 1 | 1 | inf |" in text  # (ii): never meet from (1, 2)
    summary = json.loads((out / "summary.json").read_text())
    assert summary["tables"]["table1_ring"][0]["paper"] == "stationary or P_e^T"


def test_classifier_on_known_chains():
    n = 5
    T = np.roll(np.eye(n), 1, axis=1)
    assert is_tour(T) and is_tour(T.T)
    two_cycles = np.eye(4)[[1, 0, 3, 2]]
    assert not is_tour(two_cycles)
    assert classify_chain(np.eye(n), T) == "stationary"
    assert classify_chain(T.T, T) == "P_e^T"
    assert classify_chain(np.roll(np.eye(n), 2, axis=1), T) == "Hamiltonian tour"
    A = graphs.ring(n).astype(float)
    assert classify_chain(A / A.sum(1, keepdims=True), T) == "other"


def test_every_number_of_the_summary_is_the_cores(outputs):
    """Each design's objective, the RW, stationary and reversible pursuers' objectives and
    the lower bound are recomputed from the instance and the saved chain by the core and
    the bound methods, not read back; a design is called certified exactly when its gap
    is at most 1e-4, and the label says so."""
    from meetingtime.paper_figures.make import load_chain
    from meetingtime.relaxations import best_reversible_pursuer, lower_bound
    from meetingtime.solvers import build_problem

    import meetingtime as mt

    out, _ = outputs
    summary = json.loads((out / "summary.json").read_text())
    designs = [d for ds in summary["grids"].values() for d in ds] + [summary["grid20x20"]]
    assert len(designs) == 7
    for d in designs:
        prob = build_problem(d["graph"], d["evader"])
        P = load_chain(out / d["chain"], prob.n)
        v = prob.verify(P)
        assert v.feasible and v.objective == pytest.approx(d["objective"], rel=1e-9)
        lb = lower_bound(prob, d["bound_method"], incumbent=P).lower_bound
        assert lb == pytest.approx(d["lower_bound"], rel=1e-9)
        assert lb <= d["objective"] * (1 + 1e-9)
        assert d["gap"] == pytest.approx(max(0.0, (d["objective"] - lb) / d["objective"]),
                                         abs=1e-12)
        assert d["certified"] == (d["gap"] <= 1e-4)
        assert "starts" in d["found_by"] or "global search" in d["found_by"]
        if "rw_pursuer" not in d:
            continue
        R = mt.random_walk(prob.adjacency)
        assert d["rw_pursuer"] == pytest.approx(
            mt.mean_meeting_time(R, prob.P_e, mt.stationary_distribution(R), prob.pi_e))
        assert d["stationary_pursuer"] == pytest.approx(
            mt.mean_meeting_time(np.eye(prob.n), prob.P_e, prob.pi_p, prob.pi_e))
        if d["reversible_pursuer"] is not None:
            method = "sdp" if prob.n <= 9 else "mirror"
            Rv = best_reversible_pursuer(prob.adjacency, prob.P_e, prob.pi_e, prob.pi_p,
                                         method=method)
            assert d["reversible_pursuer"] == pytest.approx(Rv.objective, rel=1e-6)
            assert d["objective"] <= d["reversible_pursuer"] * (1 + 1e-9)
    for r in (r for rows in summary["tables"].values() for r in rows):
        prob = build_problem(f"{r['graph']}:{r['n']}", r["evader"])
        P = load_chain(out / r["chain"], prob.n)
        v = prob.verify(P)
        assert v.feasible and v.objective == pytest.approx(r["objective"], rel=1e-9)
        lb = lower_bound(prob, r["bound_method"], incumbent=P).lower_bound
        assert lb == pytest.approx(r["lower_bound"], rel=1e-9)
        assert r["certified"] == (r["gap"] <= 1e-4)
        if r["evader"] == "fast":  # the union bound (n + 1)/2 is attained: certified
            assert r["certified"]
    fast = next(d for d in summary["grids"]["3"] if d["evader"] == "fast")
    assert fast["certified"] is False or fast["bound_method"] in ("union", "hunter")
    assert summary["grid20x20"]["objective"] == pytest.approx(477.3505996897, abs=1e-6)


def test_the_design_label_says_what_is_known():
    from meetingtime.paper_figures.figures import design_label

    cert = {"certified": True, "bound_method": "union", "lower_bound": 3.0, "gap": 0.0}
    assert design_label(cert, "x").startswith("certified optimal")
    cert = {"certified": False, "bound_method": "hunter", "lower_bound": 6.0912, "gap": 0.365}
    text = design_label(cert, "multistart SQP, 6 starts")
    assert text == ("best found (multistart SQP, 6 starts); lower bound 6.091 (hunter), "
                    "gap 36.5 %")


def test_an_unknown_budget_is_refused(tmp_path):
    with pytest.raises(mt_errors.InvalidOptionError, match="budget"):
        make_all(tmp_path, budget="huge", progress=False)
