"""Coarse-to-fine starts on grids (solvers.multilevel) and their benchmark (bench.multilevel)."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from meetingtime.solvers.multilevel import prolong_grid_flows, prolong_grid_start
from meetingtime.solvers.problems import build_problem

from meetingtime import graphs
from meetingtime.errors import DimensionMismatchError, GraphError, InvalidOptionError


def coarse_flows(rows, cols, seed):
    prob = build_problem(f"grid:{rows}x{cols}", "rw")
    P = prob.to_matrix(prob.random_feasible(seed))
    return prob.pi_p[:, None] * P


def aggregate(W, rows, cols, f):
    """Sum the fine flows over blocks: B(u) = (r // f, c // f) of fine node u = r * C + c."""
    C = f * cols
    block = np.array([(u // C // f) * cols + (u % C) // f for u in range(W.shape[0])])
    n_c = rows * cols
    agg = np.zeros((n_c, n_c))
    np.add.at(agg, (block[:, None], block[None, :]), W)
    return agg


@settings(max_examples=20, deadline=None)
@given(rows=st.integers(1, 4), cols=st.integers(2, 4), f=st.integers(1, 3),
       seed=st.integers(0, 10**6))
def test_prolonged_flows_aggregate_back_to_the_coarse_flows_on_the_fine_grid(rows, cols, f,
                                                                              seed):
    F_c = coarse_flows(rows, cols, seed)
    W = prolong_grid_flows(F_c, rows, cols, f)
    A = graphs.grid(f * rows, f * cols)
    assert np.all(W >= 0) and np.all(W[~A] == 0)  # only edges and self-loops of the fine grid
    # the flow between blocks B and B' is the coarse flow F_c[B, B'], within B F_c[B, B]
    np.testing.assert_allclose(aggregate(W, rows, cols, f), F_c, atol=1e-15)


def test_factor_one_is_the_identity():
    F_c = coarse_flows(3, 4, 7)
    np.testing.assert_array_equal(prolong_grid_flows(F_c, 3, 4, 1), F_c)


@pytest.mark.parametrize("seed", [None, 0, 5])
def test_prolonged_start_is_feasible_with_every_edge_positive(seed):
    coarse, fine = build_problem("grid:3x3", "rw"), build_problem("grid:6x6", "rw")
    P_c = coarse.to_matrix(coarse.random_feasible(2))
    x = prolong_grid_start(fine, P_c, coarse.pi_p, 3, 3, seed=seed)
    P = fine.to_matrix(x)
    ver = fine.verify(P)
    assert ver.feasible and math.isfinite(ver.objective)
    assert np.all(x > 0)
    # the coarse circulation survives: the net flow between blocks 0 and 1 keeps its sign
    W = aggregate(fine.pi_p[:, None] * P, 3, 3, 2)
    F_c = coarse.pi_p[:, None] * P_c
    net_c, net_f = F_c - F_c.T, W - W.T
    big = np.abs(net_c) > 0.2 * np.abs(net_c).max()
    assert np.all(np.sign(net_f[big]) == np.sign(net_c[big]))


def test_bad_input_raises_our_errors():
    coarse, fine = build_problem("grid:2x2", "rw"), build_problem("grid:4x4", "rw")
    P_c = coarse.to_matrix(coarse.random_feasible(0))
    with pytest.raises(DimensionMismatchError, match="2 x 3 grid has 6 nodes"):
        prolong_grid_flows(np.eye(4), 2, 3)
    with pytest.raises(InvalidOptionError, match="factor"):
        prolong_grid_flows(np.eye(4), 2, 2, 0)
    with pytest.raises(InvalidOptionError, match="epsilon"):
        prolong_grid_start(fine, P_c, coarse.pi_p, 2, 2, epsilon=0.0)
    with pytest.raises(DimensionMismatchError, match="6 x 6 grid"):
        prolong_grid_start(fine, P_c, coarse.pi_p, 3, 3)
    ring = build_problem("ring:16", "rw")  # 16 nodes, but not the 4 x 4 grid
    with pytest.raises(GraphError, match="not the 4 x 4 grid"):
        prolong_grid_start(ring, P_c, coarse.pi_p, 2, 2)


def test_bench_multilevel_summary_by_hand_and_real_jobs(tmp_path):
    from meetingtime.bench import multilevel as bm

    def row(mode, i, obj, coarse=math.nan):
        return {"grid": "4x4", "mode": mode, "index": i, "status": "ok", "objective": obj,
                "kkt": 1e-9, "feasible": True, "seconds": 1.0 + i, "iterations": 5,
                "coarse_objective": coarse, "coarse_seconds": 2.5 if coarse == coarse else
                math.nan, "wall_seconds": 3.0, "error": ""}

    rows = [row("prolonged", 0, 10.000001, 4.0), row("prolonged", 1, 10.5, 4.0),
            row("random", 0, 10.0), row("random", 1, 11.0)]
    summ = {s["mode"]: s for s in bm.summarise(rows)}
    assert summ["prolonged"]["hits"] == 1 and summ["random"]["hits"] == 1  # F* = 10.0
    assert summ["prolonged"]["median"] == pytest.approx(10.2500005)
    assert summ["random"]["seconds"] == pytest.approx(1.5)
    assert bm.summarise(rows, best={"4x4": 9.0})[0]["hits"] == 0
    bm.write_report(rows, tmp_path, n_starts=2, workers=1)
    text = (tmp_path / "multilevel.md").read_text()
    assert "| 4x4 | 10.000000 | prolonged | 4.000000 | 2.5 | 2 | 1 |" in text
    back = bm.load_rows(tmp_path / "multilevel.csv")
    assert [r["objective"] for r in back] == [r["objective"] for r in rows]
    # real jobs: the 2 x 2 grid solved, prolonged to 4 x 4 and solved from there
    out = bm._job(4, "prolonged", 2, 1.0)["starts"]
    assert len(out) == 2 and all(s["feasible"] for s in out)
    assert math.isfinite(out[0]["coarse_objective"])
    rnd = bm._job(4, "random", 1, 1.0)["starts"][0]
    assert rnd["feasible"] and math.isnan(rnd["coarse_objective"])


def test_bench_multilevel_cli_rewrites_a_report_and_refuses_odd_sides(tmp_path, capsys):
    from meetingtime.bench import multilevel as bm

    from meetingtime.cli import main

    rows = [{"grid": "4x4", "mode": "random", "index": 0, "status": "ok", "objective": 7.5,
             "kkt": 1e-9, "feasible": True, "seconds": 1.0, "iterations": 3,
             "coarse_objective": math.nan, "coarse_seconds": math.nan, "wall_seconds": 2.0,
             "error": ""}]
    bm.write_report(rows, tmp_path, n_starts=1, workers=1)
    out = tmp_path / "again"
    assert main(["bench", "multilevel", "--from-csv", str(tmp_path / "multilevel.csv"),
                 "--out", str(out)]) == 0
    assert "| 4x4 | 7.500000 | random |" in (out / "multilevel.md").read_text()
    with pytest.raises(SystemExit):
        main(["bench", "multilevel", "--sides", "5"])
    assert "even" in capsys.readouterr().err
    assert main(["bench", "multilevel", "--from-csv", str(tmp_path / "none.csv")]) == 2


def test_run_multilevel_refuses_an_odd_side_with_our_error():
    from meetingtime.bench.multilevel import run_multilevel

    with pytest.raises(InvalidOptionError, match="grid side 5 is odd"):
        run_multilevel(sides=(4, 5), n_starts=1, progress=False)
