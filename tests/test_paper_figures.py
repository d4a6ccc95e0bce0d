"""``meetingtime figures``: every output produced, the classifier gives the paper's answers,
the lemma checks hold (not the pixels)."""

from __future__ import annotations

import json
import re
from pathlib import Path

import numpy as np
import pytest
from meetingtime.paper_figures import classify_chain, is_tour, make_all

from meetingtime import graphs

README = Path(__file__).parents[1] / "paper_figures" / "README.md"


@pytest.fixture(scope="module")
def outputs(tmp_path_factory):
    out = tmp_path_factory.mktemp("figures")
    return out, make_all(out, large_side=4, starts=4, progress=False)


def test_every_output_is_produced_and_indexed(outputs):
    out, res = outputs
    for f in res["index"]:
        p = out / f
        assert p.exists() and p.stat().st_size > 200, f
    stems = {Path(f).name for f in res["index"]}
    for want in ("fig1_two_node.png", "fig1_two_node.pdf", "table1_ring.md", "table1_ring.tex",
                 "table2_complete.md", "table2_complete.tex", "fig2_grid_rw.pdf",
                 "fig3_grid_entropy.png", "fig4_grid_fast.pdf", "capture_grid3x3.png"):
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
