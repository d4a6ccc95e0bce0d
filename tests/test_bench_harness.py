"""The bench harness: resume after kill -9, timeouts and crashes recorded, scoring that does
not trust the solvers' claims, the aggregate metrics on hand-made data, dask == local."""

from __future__ import annotations

import json
import os
import signal
import sqlite3
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

HERE = Path(__file__).parent
sys.path.insert(0, str(HERE))

from meetingtime.bench import ResultStore, load_results, load_suite  # noqa: E402
from meetingtime.bench.executors import LocalExecutor  # noqa: E402
from meetingtime.bench.metrics import (  # noqa: E402
    data_profile,
    performance_profile,
    score,
    shifted_geomean,
    solve_time_from_trace,
)
from meetingtime.bench.report import write_report  # noqa: E402
from meetingtime.bench.suites import Instance, Suite, SuiteError  # noqa: E402
from meetingtime.bench.sweep import run_sweep  # noqa: E402


def _suite(n_inst=2, name="fake"):
    return Suite(name, "design",
                 tuple(Instance(f"ring{n}", f"ring:{n}", "rw", "uniform")
                       for n in range(4, 4 + n_inst)), ("bench_helpers:honest",))


def _env():
    env = dict(os.environ)
    env["PYTHONPATH"] = os.pathsep.join([str(HERE), env.get("PYTHONPATH", "")])
    return env


def test_timeout_crash_and_liar_are_recorded_and_scored(tmp_path):
    suite = _suite(1)
    methods = ["bench_helpers:honest", "bench_helpers:liar", "bench_helpers:hang_method",
               "bench_helpers:segfault_method", "sqp/daqp"]
    s = run_sweep(suite, tmp_path, methods=methods, time_limit=1.0, progress=False,
                  executor=LocalExecutor(2))
    assert s.done == 5
    df = score(load_results(tmp_path))
    by = df.set_index("method")
    # the hang is killed at the limit plus the grace period, and the sweep went on
    assert by.loc["bench_helpers:hang_method", "status"] == "timeout"
    assert by.loc["bench_helpers:segfault_method", "status"] == "crash"
    assert "exit code -11" in by.loc["bench_helpers:segfault_method", "error"]
    liar = by.loc["bench_helpers:liar"]
    assert liar["found"] and not liar["feasible"] and not liar["success"]
    assert liar["max_residual"] >= 0.4  # row sums 1/2, recomputed by the core
    honest, sqp = by.loc["bench_helpers:honest"], by.loc["sqp/daqp"]
    assert honest["feasible"] and sqp["success"]
    # the best known objective is the verified optimum, not the liar's claim of 1.0
    assert by["best_known"].iloc[0] == pytest.approx(sqp["objective"])
    assert honest["objective"] > sqp["objective"] and not honest["success"]
    # correct rate: claimed successes that are real
    claimed = df[df["found"]]
    assert set(claimed["method"]) >= {"bench_helpers:liar", "bench_helpers:honest"}
    assert not claimed.set_index("method").loc["bench_helpers:liar", "correct"]
    report = write_report(tmp_path, "fake").read_text()
    assert "| `sqp/daqp` | 1 | 100 | 100 | 100 |" in report
    assert "timeout" in report and "crash" in report


def test_report_names_n_of_an_instance_whose_first_run_timed_out(tmp_path):
    """A killed run records no ``n``: the instance table used to print ``nan`` for it."""
    run_sweep(_suite(1), tmp_path, methods=["bench_helpers:hang_method", "sqp/daqp"],
              time_limit=1.0, progress=False, executor=LocalExecutor(1))
    report = write_report(tmp_path, "fake").read_text()
    assert "| ring4 | 4 | " in report and "nan" not in report


def test_resume_after_kill_loses_and_duplicates_nothing(tmp_path):
    spec = {"name": "slow", "kind": "design", "methods": ["bench_helpers:slow"],
            "instances": [{"name": f"ring{n}", "graph": f"ring:{n}", "evader": "rw",
                           "pi_p": "uniform"} for n in range(3, 15)]}
    sfile = tmp_path / "slow.json"
    sfile.write_text(json.dumps(spec))
    cmd = [sys.executable, "-m", "meetingtime.cli", "bench", "run", "--suite", str(sfile),
           "--results", str(tmp_path), "--time-limit", "30", "-q", "--no-report"]
    p = subprocess.Popen(cmd, env=_env(), start_new_session=True)
    db = tmp_path / "results.sqlite"
    t0 = time.time()
    count = 0
    while time.time() - t0 < 120:
        if db.exists():
            with sqlite3.connect(db) as con:
                try:
                    count = con.execute("SELECT COUNT(*) FROM runs").fetchone()[0]
                except sqlite3.OperationalError:
                    count = 0
            if count >= 3:
                break
        time.sleep(0.1)
    os.killpg(p.pid, signal.SIGKILL)  # the sweep and its children, no clean-up
    p.wait()
    assert 3 <= count < 12, "the sweep must be killed mid-way for this test to mean anything"
    before = load_results(tmp_path)
    assert before["status"].eq("ok").all() and before["feasible"].all()
    done_before = dict(zip(before["instance"], before["finished"], strict=True))
    subprocess.run(cmd, env=_env(), check=True, timeout=300)
    after = load_results(tmp_path)
    assert len(after) == 12 and after["instance"].is_unique
    for inst, fin in done_before.items():  # what had finished was kept, not rerun
        assert after.set_index("instance").loc[inst, "finished"] == fin
    # --rerun-failed with nothing failed reruns nothing; --rerun reruns all
    out = subprocess.run([*cmd, "--rerun-failed"], env=_env(), check=True,
                         capture_output=True, text=True, timeout=300).stdout
    assert "12 already stored, 0 run" in out


def test_rerun_failed_redoes_only_failures(tmp_path):
    suite = _suite(2)
    run_sweep(suite, tmp_path, methods=["bench_helpers:liar", "bench_helpers:honest"],
              time_limit=10, progress=False)
    ids = load_results(tmp_path).set_index(["instance", "method"])["id"]
    s = run_sweep(suite, tmp_path, methods=["bench_helpers:liar", "bench_helpers:honest"],
                  time_limit=10, progress=False, rerun_failed=True)
    assert s.skipped == 2 and s.done == 2
    ids2 = load_results(tmp_path).set_index(["instance", "method"])["id"]
    for key in ids.index:
        changed = ids[key] != ids2[key]
        assert changed == (key[1] == "bench_helpers:liar")


def test_dask_local_cluster_equals_local(tmp_path):
    pytest.importorskip("distributed")
    from meetingtime.bench.executors import DaskExecutor

    os.environ["PYTHONPATH"] = _env()["PYTHONPATH"]
    suite = _suite(2)
    methods = ["sqp/daqp", "bench_helpers:liar"]
    run_sweep(suite, tmp_path / "local", methods=methods, time_limit=30, progress=False)
    ex = DaskExecutor(None, 2)
    try:
        run_sweep(suite, tmp_path / "dask", methods=methods, time_limit=30, progress=False,
                  executor=ex)
    finally:
        ex.close()
    cols = ["instance", "method", "status", "found", "feasible", "objective", "max_residual"]
    a = load_results(tmp_path / "local").sort_values(["instance", "method"])[cols]
    b = load_results(tmp_path / "dask").sort_values(["instance", "method"])
    assert set(b["executor"]) == {"dask"}
    pd.testing.assert_frame_equal(a.reset_index(drop=True), b[cols].reset_index(drop=True),
                                  rtol=1e-9)


def test_shifted_geomean_by_hand():
    assert shifted_geomean([1.0, 4.0], shift=0.0) == pytest.approx(2.0)
    # (1+1)(7+1) = 16 -> sqrt = 4 -> minus the shift
    assert shifted_geomean([1.0, 7.0], shift=1.0) == pytest.approx(3.0)
    assert shifted_geomean([0.0, 0.0], shift=0.01) == pytest.approx(0.0, abs=1e-15)
    with pytest.raises(ValueError):
        shifted_geomean([1.0, np.inf])


def test_performance_and_data_profiles_by_hand():
    times = {"A": {"p1": 1.0, "p2": 2.0, "p3": np.inf},
             "B": {"p1": 2.0, "p2": 1.0, "p3": 4.0}}
    prof = performance_profile(times, [1.0, 2.0, 10.0])
    # A: ratio 1 on p1, 2 on p2, never p3; B: 2 on p1, 1 on p2, 1 on p3 (only solver)
    np.testing.assert_allclose(prof["A"], [1 / 3, 2 / 3, 2 / 3])
    np.testing.assert_allclose(prof["B"], [2 / 3, 1.0, 1.0])
    trace = [(0.0, 10.0), (0.5, 5.0), (2.0, 1.0 + 1e-4)]
    assert solve_time_from_trace(trace, 10.0, 1.0, 1e-3) == 2.0
    assert solve_time_from_trace(trace, 10.0, 1.0, 0.5) == 0.5
    assert solve_time_from_trace(trace, 10.0, 1.0, 1e-6) == np.inf
    dp = data_profile({"A": {"p1": 0.5, "p2": np.inf}}, [0.1, 1.0])
    np.testing.assert_allclose(dp["A"], [0.0, 0.5])


def test_suites_load_and_validate(tmp_path):
    paper = load_suite("paper")
    assert len(paper.instances) == 15 and paper.kind == "design"
    assert {i.evader for i in paper.instances} == {"rw", "entropy", "fast"}
    assert load_suite("scaling").instances[-1].graph.startswith("rgg:400")
    f = tmp_path / "s.yaml"
    f.write_text("name: y\nkind: design\ninstances:\n  - {name: a, graph: 'ring:4'}\n")
    assert load_suite(str(f)).instances[0].graph == "ring:4"
    with pytest.raises(SuiteError):
        load_suite("no_such_suite")
    with pytest.raises(SuiteError):
        Suite("d", "design", (Instance("a", "ring:4"), Instance("a", "ring:5")), ())
    with pytest.raises(SuiteError):
        run_sweep(_suite(1), tmp_path, methods=["sqp/nosuchqp"], progress=False)
    with ResultStore(tmp_path) as st:
        assert st.count() == 0


def test_bench_hessian_job_compares_both_ways():
    from meetingtime.bench.hessian import _job

    out = _job(4, True)
    assert out["m"] == 64 and out["difference"] < 1e-9 and out["hvp_check"] < 1e-9
    assert out["structured_seconds"] > 0 and out["solves_seconds"] > 0


def test_ert_and_basin_summary_by_hand(tmp_path):
    from meetingtime.bench.basins import ert, summarise, write_report

    assert ert([1.0, 2.0, 3.0], [True, False, True]) == pytest.approx(3.0)
    assert ert([1.0, 2.0], [False, False]) == np.inf

    def row(method, i, obj, sec, status="ok", feasible=True):
        return {"grid": "g", "method": method, "qp_solver": "", "index": i, "start": f"s{i}",
                "status": status, "feasible": feasible, "objective": obj, "seconds": sec}

    rows = [row("sqp", 0, 10.0, 1.0), row("sqp", 1, 10.5, 1.0), row("slsqp", 0, 10.0, 3.0),
            row("slsqp", 1, 9.0, 3.0, feasible=False),  # infeasible: neither best nor hit
            row("slsqp", 2, np.nan, 5.0, status="timeout")]
    fstar, summ = summarise(rows)
    assert fstar == {"g": 10.0}
    by = {s["method"]: s for s in summ}
    assert by["sqp"]["successes"] == 1 and by["sqp"]["ert_seconds"] == pytest.approx(2.0)
    assert by["slsqp"]["successes"] == 1 and by["slsqp"]["ert_seconds"] == pytest.approx(11.0)
    assert by["slsqp"]["verified"] == 1 and by["sqp"]["distinct_minima"] == 2
    # quartiles of the sample (linear between order statistics), never outside [best, worst]
    assert (by["sqp"]["q1"], by["sqp"]["median"], by["sqp"]["q3"]) == \
        pytest.approx((10.125, 10.25, 10.375))
    assert by["slsqp"]["q1"] == by["slsqp"]["q3"] == 10.0
    # within 1 % of F*: 10.05 counts there, not at 1e-6
    _, summ3 = summarise([*rows, row("sqp", 2, 10.05, 1.0)])
    s3 = {s["method"]: s for s in summ3}["sqp"]
    assert s3["successes"] == 1 and s3["successes_loose"] == 2
    assert s3["ert_loose_seconds"] == pytest.approx(1.5)
    # a better value known from elsewhere: no run reaches it
    _, summ2 = summarise(rows, best={"g": 9.5})
    assert all(s["successes"] == 0 and s["ert_seconds"] == np.inf for s in summ2)
    write_report(rows, tmp_path, 60.0, 3)
    text = (tmp_path / "basins.md").read_text()
    assert "slsqp 5.5x" in text and "| g | s1 | 10.50000 | infeasible |" in text


def test_bench_basins_runs_every_start_in_its_own_process():
    from meetingtime.bench.basins import run_basins
    from meetingtime.solvers import starting_points
    from meetingtime.solvers.problems import build_problem

    rows = run_basins(sides=(3,), n_starts=2, time_limit=60, progress=False,
                      methods={"sqp"})
    labels = [lab for lab, _ in starting_points(build_problem("grid:3x3", "rw"), 2)]
    assert [r["start"] for r in rows] == labels
    assert all(r["status"] == "ok" and r["feasible"] for r in rows)


def test_bench_basins_ablation_variant_is_sqp_without_the_backoff():
    from meetingtime.bench.basins import run_basins
    from meetingtime.bench.hopping import VARIANTS
    from meetingtime.solvers import design_pursuer, starting_points
    from meetingtime.solvers.problems import build_problem

    method, options = VARIANTS["sqp-no-backoff"]
    prob = build_problem("grid:4x4", "rw")
    x0 = starting_points(prob, 1)[0][1]
    res = design_pursuer(prob, method=method, qp_solver="daqp", x0=x0, **options)
    assert res.extras["curvature_backoffs"] == 0
    assert design_pursuer(prob, qp_solver="daqp", x0=x0).extras["curvature_backoffs"] > 0
    rows = run_basins(sides=(3,), n_starts=1, time_limit=60, progress=False,
                      methods={"sqp-no-backoff"})
    assert [r["method"] for r in rows] == ["sqp-no-backoff"]
    assert rows[0]["status"] == "ok" and rows[0]["feasible"]


def test_bench_basins_runs_the_limited_memory_sqp_with_its_sparse_backend():
    from meetingtime.bench.basins import PLAN, run_basins
    from meetingtime.solvers import design_pursuer, starting_points
    from meetingtime.solvers.problems import build_problem

    assert ("sqp-lbfgs", "piqp", 20) in PLAN
    rows = run_basins(sides=(3,), n_starts=1, time_limit=60, progress=False,
                      methods={"sqp-lbfgs"})
    assert [(r["method"], r["qp_solver"]) for r in rows] == [("sqp-lbfgs", "piqp")]
    assert rows[0]["status"] == "ok" and rows[0]["feasible"]
    prob = build_problem("grid:3x3", "rw")
    direct = design_pursuer(prob, method="sqp-lbfgs", qp_solver="piqp",
                            x0=starting_points(prob, 1)[0][1])
    assert float(rows[0]["objective"]) == pytest.approx(direct.objective, rel=1e-6)


def test_design_report_speedups_respect_the_objective_and_a_known_best(tmp_path):
    from meetingtime.bench.design import write_report as write_design

    def row(method, qp, sec, obj, limit=600.0, solver_status="converged"):
        return {"grid": "10x10", "method": method, "qp_solver": qp, "starts": 1, "status": "ok",
                "solver_status": solver_status, "feasible": True, "seconds": sec,
                "objective": obj, "limit": limit, "kkt": 1e-9, "iterations": 10}

    rows = [row("sqp", "daqp", 2.0, 100.0), row("slsqp", "", 9.0, 100.0),
            row("ipopt", "", 8.0, 99.0, limit=1200.0)]
    write_design(rows, tmp_path, 600.0, known={"10x10": 98.0})
    text = (tmp_path / "design.md").read_text()
    assert "slsqp 4.5x; ipopt 4.0x (**SQP's objective worse**" in text
    assert "10x10 ipopt x1: 1200 s" in text
    # the gap is measured against the known best (98), not the best run (99)
    assert "| 2.0e-02 |" in text and "| 1.0e-02 |" in text


def test_design_repeats_keep_the_median_and_never_average_a_failure_away():
    from meetingtime.bench.design import _median_run, _time_cell

    ok = [{"status": "ok", "seconds": s, "objective": 1.0} for s in (3.0, 1.0, 2.0)]
    med = _median_run(ok)
    assert med["seconds"] == 2.0 and med["seconds_min"] == 1.0 and med["seconds_max"] == 3.0
    assert _time_cell(med) == "2.00 (1.00–3.00, 3 runs)"
    bad = _median_run([ok[0], {"status": "timeout", "seconds": 9.0}, ok[1]])
    assert bad["status"] == "timeout" and bad["repeats"] == 3


@pytest.mark.parametrize("argv", [["basins", "--best", "10x10"], ["basins", "--best", "=3"],
                                  ["design", "--best", "8x8=abc"], ["design", "--repeat", "0"],
                                  ["basins", "--starts", "-2"], ["design", "--sides", "4,x"],
                                  ["hopping", "--sides", "1"], ["hessian", "--sides", ""],
                                  ["hopping", "--budget", "8=-5"], ["hopping", "--budget", "8"],
                                  ["hopping", "--runs", "0"]])
def test_bench_options_reject_bad_values_with_a_usage_error(argv, capsys):
    from meetingtime.cli import main

    with pytest.raises(SystemExit) as exc:
        main(["bench", *argv])
    assert exc.value.code == 2
    err = capsys.readouterr().err
    assert any(t in err for t in ("GRID=VALUE", "positive integer", "grid sides like",
                                  "budgets look like"))


@pytest.mark.parametrize("command", ["run", "bounds", "linsolve", "relaxations", "design",
                                     "basins", "qp", "relink"])
@pytest.mark.parametrize("seconds", ["0", "-1", "nan", "inf", "ten"])
def test_every_bench_time_limit_takes_positive_seconds_only(command, seconds, capsys):
    """``--time-limit`` of each bench command is finite seconds > 0: a usage error before
    anything runs (``-1`` used to reach the solves, which returned their start)."""
    from meetingtime.cli import main

    with pytest.raises(SystemExit) as exc:
        main(["bench", command, "--time-limit", seconds])
    assert exc.value.code == 2
    assert f"expected seconds > 0, not {seconds!r}" in capsys.readouterr().err


def test_positive_seconds_returns_the_number():
    from meetingtime.bench._report import positive_seconds

    assert positive_seconds("2.5") == 2.5 and positive_seconds("1e-9") == 1e-9


def test_best_known_values_parses_several_grids():
    from meetingtime.bench._report import best_known_values

    assert best_known_values("8x8=73.9, 10x10=116.0") == {"8x8": 73.9, "10x10": 116.0}


def test_bench_basins_names_a_missing_csv(capsys, tmp_path):
    from meetingtime.cli import main

    assert main(["bench", "basins", "--from-csv", str(tmp_path / "no.csv"),
                 "--out", str(tmp_path)]) == 2
    assert "no such CSV file" in capsys.readouterr().err


def test_qp_replay_solves_every_recorded_qp_in_both_forms():
    """The replay bench records one SQP run's QPs and solves each as recorded and with the
    row sums eliminated (solvers.rowsum); daqp solves all of them in both forms."""
    from meetingtime.bench.qp_replay import run_qp_replay

    rows = run_qp_replay(("grid:3x3",), time_limit=120.0, progress=False, max_qps=4,
                         backends=("daqp",))
    assert [r["form"] for r in rows] == ["direct", "rowsum"]
    for r in rows:
        assert r["status"] == "ok", r
        assert r["qps"] == 4 and r["found"] == 4 and r["success"] == 4, r


@pytest.mark.parametrize("argv, text", [(["--forms", "direct,foo"], "unknown QP form"),
                                        (["--backends", "nosuch"], "unknown QP backend")])
def test_bench_qp_names_a_bad_form_or_backend_before_any_run(argv, text, capsys, tmp_path):
    from meetingtime.cli import main

    assert main(["bench", "qp", "--out", str(tmp_path), *argv]) == 2
    assert text in capsys.readouterr().err
    assert not (tmp_path / "qp_replay.md").exists()


def test_design_runs_warm_up_the_same_method_and_backend_untimed(monkeypatch):
    """A design run first solves the 2 x 2 grid with its own method and QP backend (so the
    lazy imports of qpsolvers and its backends are not solve time); a user method
    (``module:function``) is called cold."""
    import meetingtime.bench.kinds as kinds
    from meetingtime.bench.settings import PRESETS

    calls = []
    monkeypatch.setattr(kinds, "warm_up", lambda method, **kw: calls.append((method, kw)))
    inst = {"name": "ring5-rw", "graph": "ring:5", "evader": "rw"}
    s = PRESETS["default"].to_dict()
    row = kinds.run_design(inst, "sqp/daqp", s, 0, 30.0)
    assert row["feasible"] and calls == [("sqp", {"qp_solver": "daqp"})]
    kinds.run_design(inst, "slsqp", s, 0, 30.0)
    assert calls[-1] == ("slsqp", {})
    n = len(calls)
    kinds.run_design(inst, "tests.test_bench_harness:_user_method", s, 0, 30.0)
    assert len(calls) == n


def _user_method(problem, x0, settings, time_limit):
    return {"P": problem.to_matrix(x0), "found": True}


def test_watch_parent_ends_a_process_once_its_parent_is_gone():
    """The guard of isolated runs and worker pools (``meetingtime._process``): a process
    whose parent pid is gone exits with code 70 instead of running on."""
    import subprocess
    import sys

    parent = subprocess.Popen([sys.executable, "-c", "import time; time.sleep(1.0)"])
    child = subprocess.Popen([sys.executable, "-c",
                              "import time; from meetingtime._process import watch_parent; "
                              f"watch_parent({parent.pid}, period=0.05); time.sleep(120)"])
    try:
        parent.wait()  # (reaped: a zombie's pid would still answer the probe)
        assert child.wait(timeout=60) == 70
    finally:
        child.kill()


def test_every_committed_report_is_indexed_and_every_indexed_one_exists():
    """``bench/results/README.md`` names every committed report (a Markdown file under
    ``bench/results/``; the reports inside a study's folder by one of them or the folder),
    and each path it names exists: a new report left out of the index, or a report moved
    away from it, fails here."""
    import re

    results = HERE.parent / "bench" / "results"
    text = (results / "README.md").read_text()
    named = set(re.findall(r"`([\w./-]+(?:\.md|/))`", text))
    assert len(named) >= 40
    for path in named:
        assert (results / path).exists(), f"bench/results/README.md names missing {path}"
    for p in results.rglob("*.md"):
        rel = p.relative_to(results).as_posix()
        if rel == "README.md":
            continue
        folder = rel.split("/")[0] + "/"
        assert rel in named or (folder != rel + "/" and any(
            n.startswith(folder) for n in named)), f"{rel} is not in bench/results/README.md"


def test_report_header_command_pastes_back(monkeypatch):
    """The command a report names is shell-quoted: split again, it gives the same argv
    (a plan with '|' or ';' would otherwise be a pipeline)."""
    import shlex

    from meetingtime.bench._report import invocation

    argv = ["meetingtime", "bench", "hopping", "--plan", "a*2:0.02!1e-4/1e-3;0/inf/5:4|2",
            "--budget", "20=600"]
    monkeypatch.setattr(sys, "argv", argv)
    line = invocation("hopping")
    assert shlex.split(line) == ["meetingtime", *argv[1:]]
    assert "'a*2:0.02!1e-4/1e-3;0/inf/5:4|2'" in line
    monkeypatch.setattr(sys, "argv", ["pytest"])
    assert invocation("hopping") is None


def test_a_report_rebuilt_from_the_exports_of_a_fresh_clone_is_the_same(tmp_path):
    """The store is not committed; ``runs.csv``, ``known.csv`` and ``bounds.csv`` are, and
    ``bench report`` / ``load_results`` read them back where there is no store."""
    from meetingtime.bench import load_results, load_suite
    from meetingtime.bench.report import write_report
    from meetingtime.bench.store import STORE_NAME, StoreError
    from meetingtime.bench.sweep import run_sweep

    suite = load_suite("paper").select(["ring5-rw", "grid3x3-rw"])
    run_sweep(suite, tmp_path, methods=["sqp/daqp", "slsqp"], time_limit=60, progress=False)
    first = write_report(tmp_path, "paper").read_text()
    stored = load_results(tmp_path, suite="paper")
    (tmp_path / STORE_NAME).rename(tmp_path / "elsewhere.sqlite")
    for f in tmp_path.glob(STORE_NAME + "-*"):
        f.unlink()
    again = load_results(tmp_path, suite="paper")
    assert len(again) == len(stored) == 4
    for column in ("objective", "solve_seconds", "trace", "settings_spec", "residuals"):
        assert list(again[column]) == list(stored[column]), column
    second = write_report(tmp_path, "paper").read_text()
    strip = [line for line in first.splitlines() if not line.startswith("Generated")]
    assert strip == [line for line in second.splitlines() if not line.startswith("Generated")]
    (tmp_path / "paper" / "bounds.csv").unlink()  # an export of the older kind
    with pytest.raises(StoreError, match="predate"):
        write_report(tmp_path, "paper")


def test_the_first_run_in_a_fresh_clone_keeps_the_committed_bounds(tmp_path):
    """A fresh clone has the exports and no store: the first ``bench run`` of the suite
    starts its store with the exported bounds and known optima, so its report and exports
    keep them (the main job of the Quick start once overwrote them with none)."""
    import shutil

    from meetingtime.bench import load_results, load_suite
    from meetingtime.bench.report import write_report
    from meetingtime.bench.sweep import run_sweep

    src = HERE.parent / "bench" / "results" / "paper"
    shutil.copytree(src, tmp_path / "paper")
    committed = load_results(tmp_path, suite="paper", bounds=True)
    known = load_results(tmp_path, suite="paper", known=True)
    assert len(committed) > 0 and len(known) > 0
    run_sweep(load_suite("paper").select(["ring5-rw"]), tmp_path, methods=["slsqp"],
              time_limit=60, progress=False)
    report = write_report(tmp_path, "paper").read_text()
    assert "## Lower bounds by method" in report
    again = load_results(tmp_path, suite="paper", bounds=True)
    key = ["instance", "method"]
    assert (again.sort_values(key)[[*key, "lower_bound"]].values.tolist()
            == committed.sort_values(key)[[*key, "lower_bound"]].values.tolist())
    rows = load_results(tmp_path, suite="paper", known=True)
    assert sorted(rows["instance"]) == sorted(known["instance"])


def test_two_sweeps_on_one_store_share_the_work(tmp_path):
    import threading

    suite = _suite(6)
    summaries = []

    def sweep():
        summaries.append(run_sweep(suite, tmp_path, methods=["bench_helpers:slow"],
                                   time_limit=30, progress=False, executor=LocalExecutor(1)))

    threads = [threading.Thread(target=sweep) for _ in range(2)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    assert sum(s.done for s in summaries) == 6  # each run once, not twice
    assert all(s.done >= 1 for s in summaries)  # and both did some
    df = load_results(tmp_path)
    assert len(df) == 6 and df["instance"].is_unique


def test_a_claim_left_by_a_dead_sweep_is_taken_over(tmp_path):
    import socket
    import sqlite3
    import subprocess

    from meetingtime.bench.store import ResultStore

    suite = _suite(1)
    ResultStore(tmp_path).close()
    dead = subprocess.Popen(["true"])
    dead.wait()
    con = sqlite3.connect(tmp_path / "results.sqlite")
    con.execute("INSERT INTO claims VALUES (?, ?, ?, ?, ?, ?, ?, ?, ?)",
                (suite.name, "ring4", "bench_helpers:honest", "default", 0, "gone",
                 dead.pid, socket.gethostname(), "2026-01-01T00:00:00+00:00"))
    con.commit()
    con.close()
    s = run_sweep(suite, tmp_path, time_limit=30, progress=False)
    assert s.done == 1
    con = sqlite3.connect(tmp_path / "results.sqlite")
    assert con.execute("SELECT COUNT(*) FROM claims").fetchone()[0] == 0
    con.close()


def test_every_method_of_a_profile_plot_has_its_own_style():
    from meetingtime.bench.report import method_styles

    styles = method_styles([f"m{k}" for k in range(24)])
    triples = {(s["color"], s["linestyle"], s["marker"]) for s in styles.values()}
    assert len(triples) == 24


def test_the_report_writes_its_scoring_and_bounds_tables_in_booktabs_latex(tmp_path):
    """``tables.tex`` holds one booktabs table per Markdown scoring, instances and bounds
    table of ``report.md``, with the same rows; certified bounds are bold in both."""
    import re
    import shutil

    from meetingtime.bench.report import write_report

    src = HERE.parent / "bench" / "results" / "paper"
    for name in ("runs.csv", "known.csv", "bounds.csv"):
        shutil.copy(src / name, tmp_path / name)
    (tmp_path / "paper").mkdir()
    for name in ("runs.csv", "known.csv", "bounds.csv"):
        shutil.move(tmp_path / name, tmp_path / "paper" / name)
    report = write_report(tmp_path, "paper", out=tmp_path / "out").read_text()
    tex = (tmp_path / "out" / "tables.tex").read_text()
    tables = tex.split(r"\begin{table}")[1:]
    md_heads = [ln for ln in report.splitlines() if ln.startswith("| method | runs")
                or ln.startswith("| instance | n | best known") or
                ln.startswith("| instance | best known")]
    assert len(tables) == len(md_heads) >= 3
    for t in tables:
        assert t.count(r"\toprule") == t.count(r"\midrule") == t.count(r"\bottomrule") == 1
        assert r"\end{table}" in t and "**" not in t and "`" not in t
        body = t.split(r"\midrule")[1].split(r"\bottomrule")[0].strip().splitlines()
        cols = t.split(r"\begin{tabular}{")[1].split("}")[0]
        assert all(ln.count(" & ") == len(cols) - 1 for ln in body)
    bounds_md = report.split("## Lower bounds by method")[1].split("Certified global optima")[0]
    rows = [ln for ln in bounds_md.splitlines() if ln.startswith("| ")]
    bold = len(re.findall(r"\*\*", "\n".join(rows))) // 2
    assert bold == tables[-1].count(r"\textbf{") > 0


def test_exported_names_and_commit_ids_read_back_as_text(tmp_path):
    """A commit id such as ``14389e2`` (and an instance named like a number) looks numeric
    to a CSV reader; read back from the exports it is the same text."""
    import pandas as pd
    from meetingtime.bench.store import _load_exports

    (tmp_path / "s").mkdir()
    pd.DataFrame({"suite": ["s"], "instance": ["1e3"], "method": ["007"],
                  "settings": ["1"], "commit_id": ["14389e2"], "found": [True],
                  "feasible": [True]}).to_csv(tmp_path / "s" / "runs.csv", index=False)
    df = _load_exports(tmp_path, suite="s", known=False, bounds=False)
    assert df.loc[0, ["instance", "method", "settings", "commit_id"]].tolist() == \
        ["1e3", "007", "1", "14389e2"]
