"""Options mean the same in every subcommand, take effect or are rejected, and a result is
never lost to a bad output path."""

from __future__ import annotations

import json

import numpy as np
import pytest
from meetingtime.solvers import build_problem, design_pursuer

import meetingtime as mt
from meetingtime.cli import main

PI5 = np.array([0.1, 0.2, 0.3, 0.2, 0.2])


@pytest.fixture
def pi_file(tmp_path):
    path = tmp_path / "pi5.npy"
    np.save(path, PI5)
    return path


def test_build_problem_takes_the_pursuers_distribution_from_a_file(pi_file):
    default = build_problem("ring:5", "rw")
    assert np.array_equal(build_problem("ring:5", "rw", "evader").pi_p, default.pi_p)
    np.testing.assert_allclose(build_problem("ring:5", "rw", str(pi_file)).pi_p, PI5)
    np.testing.assert_allclose(build_problem("ring:5", "rw", "uniform").pi_p, 0.2)


@pytest.mark.parametrize("bad", ["foo", "0.5", "uniformly"])
def test_build_problem_rejects_what_is_not_a_distribution(bad):
    with pytest.raises(mt.InvalidOptionError, match=r"'uniform', 'evader' or a \.npy/\.csv"):
        build_problem("ring:5", "rw", bad)


def test_design_uses_pi_p_from_a_file(pi_file, capsys):
    assert main(["design", "--graph", "ring:5", "--evader", "rw", "--qp-solver", "daqp",
                 "--pi-p", str(pi_file), "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    res = design_pursuer(build_problem("ring:5", "rw", str(pi_file)), qp_solver="daqp")
    assert out["objective"] == pytest.approx(res.objective, rel=1e-8)
    default = design_pursuer(build_problem("ring:5", "rw"), qp_solver="daqp")
    assert abs(out["objective"] - default.objective) > 0.1  # it took effect


@pytest.mark.parametrize("command", [["design"], ["bound", "--method", "union"]])
def test_a_bad_pi_p_is_one_line_and_exit_2(command, capsys):
    assert main([*command, "--graph", "ring:5", "--evader", "rw", "--pi-p", "foo"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "'foo'" in err and "Traceback" not in err


def test_bound_uses_pi_p_from_a_file(tmp_path, capsys):
    """On the 2 x 3 grid the RW evader's distribution is not uniform, so the union bound's
    ``s = pi_p^T pi_e`` (and the bound) depends on ``pi_p``."""
    pi = np.array([0.3, 0.1, 0.1, 0.1, 0.1, 0.3])
    np.save(tmp_path / "pi6.npy", pi)
    bounds = []
    for extra in ([], ["--pi-p", str(tmp_path / "pi6.npy")]):
        assert main(["bound", "--graph", "grid:2x3", "--evader", "rw", "--method", "union",
                     *extra, "--json"]) == 0
        bounds.append(json.loads(capsys.readouterr().out)["lower_bound"])
    s = float(pi @ build_problem("grid:2x3", "rw").pi_e)
    union = sum(max(1 - t * s, 0.0) for t in range(int(1 / s) + 2))
    assert bounds[1] == pytest.approx(union, rel=1e-9)
    assert abs(bounds[1] - bounds[0]) > 1e-3


def test_evaluate_pi_p_evader_is_the_evaders_distribution(capsys):
    assert main(["evaluate", "--graph", "ring:5", "--pi-p", "evader", "--pi-e", "uniform",
                 "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    P = mt.random_walk(mt.graphs.ring(5))
    assert out["mean_meeting_time"] == pytest.approx(
        mt.mean_meeting_time(P, P, np.full(5, 0.2), np.full(5, 0.2)))


def test_design_save_into_a_missing_directory_fails_before_the_solve(tmp_path, capsys,
                                                                    monkeypatch):
    import meetingtime.solvers.cli as solvers_cli

    def no_solve(*args, **kwargs):
        raise AssertionError("the solve ran before --save was checked")

    monkeypatch.setattr(solvers_cli, "design_pursuer", no_solve)
    target = tmp_path / "missing" / "P.npy"
    assert main(["design", "--graph", "grid:3x3", "--evader", "rw", "--save", str(target)]) == 2
    assert "does not exist" in capsys.readouterr().err
