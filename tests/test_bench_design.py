"""The report of ``meetingtime bench design``: speed-up lines at equal or better objective."""

from meetingtime.bench.design import write_report


def _row(grid, method, qp, seconds, objective, starts=1, status="ok"):
    return {"grid": grid, "method": method, "qp_solver": qp, "starts": starts, "limit": 600.0,
            "status": status, "solver_status": "converged", "feasible": True,
            "seconds": seconds, "eval_seconds": 0.0, "qp_seconds": 0.0,
            "objective": objective, "kkt": 1e-7, "iterations": 10}


def test_design_report_has_speedups_of_both_our_methods_and_flags_objectives(tmp_path):
    rows = [_row("20x20", "sqp", "daqp", 120.0, 486.0),
            _row("20x20", "sqp-lbfgs", "piqp", 30.0, 486.0),
            _row("20x20", "slsqp", "", 720.0, 504.0),
            _row("30x30", "sqp-lbfgs", "piqp", 200.0, 1000.0)]
    write_report(rows, tmp_path, 600.0)
    text = (tmp_path / "design.md").read_text()
    assert "- 20x20: SQP 120.00 s; slsqp 6.0x (peer's objective worse)" in text
    assert "- 20x20: sqp-lbfgs (piqp) 30.00 s; sqp 4.0x; slsqp 24.0x (peer's objective worse)" \
        in text
    assert "- 30x30:" not in text  # no peer ran there: no speed-up is claimed
    rows[0]["objective"] = 480.0  # now SQP (daqp) ends lower than the limited-memory model
    write_report(rows, tmp_path, 600.0)
    text = (tmp_path / "design.md").read_text()
    assert "sqp 4.0x (**sqp-lbfgs (piqp)'s objective worse**: not a like-for-like speed-up)" \
        in text
    assert "| 30x30 | sqp-lbfgs | piqp | 1 | converged | yes | 200.00 |" in text
