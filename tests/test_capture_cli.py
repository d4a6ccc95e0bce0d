"""Capture-time distribution (exact vs Monte Carlo and vs the mean) and the CLI."""

from __future__ import annotations

import json

import numpy as np
import pytest
from conftest import random_chain

import meetingtime as mt
from meetingtime import graphs
from meetingtime.cli import main


def test_capture_probability_mean_is_the_meeting_time():
    """E[T] = sum_{t>=0} P(T > t): the survival sum reproduces M[i, j] and the mean."""
    rng = np.random.default_rng(2)
    A = graphs.grid(2, 3)
    P_p = random_chain(rng, 6, "dense") * A
    P_p /= P_p.sum(1, keepdims=True)
    P_e = mt.random_walk(A)
    M = mt.meeting_times(P_p, P_e)
    cdf = mt.capture_probability(P_p, P_e, 3000, start=(0, 5))
    assert np.all(np.diff(cdf) >= -1e-15) and cdf[-1] == pytest.approx(1.0, abs=1e-12)
    assert 1 + np.sum(1 - cdf[:-1]) == pytest.approx(M[0, 5], rel=1e-9)
    cdf_pi = mt.capture_probability(P_p, P_e, 3000)
    F = mt.mean_meeting_time(P_p, P_e)
    assert 1 + np.sum(1 - cdf_pi[:-1]) == pytest.approx(F, rel=1e-9)


def test_capture_probability_against_monte_carlo():
    P = mt.random_walk(graphs.ring(5))
    sim = mt.simulate_meeting(P, P, 0, 2, runs=20_000, seed=5)
    cdf = mt.capture_probability(P, P, 10, start=(0, 2))
    emp = np.array([(sim.times <= t).mean() for t in range(1, 11)])
    se = np.sqrt(cdf * (1 - cdf) / 20_000)
    assert np.all(np.abs(emp - cdf) <= 4.5 * se + 1e-12)


def test_capture_never_for_never_meeting_pairs_and_union_bound():
    n = 6
    C = np.zeros((n, n))
    C[np.arange(n), (np.arange(n) + 1) % n] = 1
    assert np.all(mt.capture_probability(C.T, C, 50, start=(0, 1)) == 0)
    # union (Kac) bound: from pi_p x pi_e, P(T <= t) <= t * pi_p^T pi_e
    P = mt.random_walk(graphs.grid(3, 3))
    pi = mt.stationary_distribution(P)
    cdf = mt.capture_probability(P, np.eye(9), 30, start=np.outer(pi, pi))
    s = pi @ pi
    assert np.all(cdf <= np.arange(1, 31) * s + 1e-12)


def test_capture_probability_bad_input():
    P = mt.random_walk(graphs.ring(4))
    with pytest.raises(mt.MeetingTimeError, match="horizon"):
        mt.capture_probability(P, P, 0)
    with pytest.raises(mt.MeetingTimeError, match="outside"):
        mt.capture_probability(P, P, 3, start=(0, 9))
    with pytest.raises(mt.MeetingTimeError, match="runs"):
        mt.simulate_meeting(P, P, 0, 1, runs=0, seed=0)


def test_simulation_is_reproducible_with_a_seed():
    P = mt.random_walk(graphs.ring(5))
    a = mt.simulate_meeting(P, P, 0, 2, runs=100, seed=9).times
    b = mt.simulate_meeting(P, P, 0, 2, runs=100, seed=9).times
    assert np.array_equal(a, b)


def test_cli_evaluate_json(capsys):
    assert main(["evaluate", "--graph", "ring:5", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["mean_meeting_time"] == pytest.approx(5.909090909, rel=1e-9)
    assert out["never_meet_pairs"] == 0


def test_cli_evaluate_matrix_files_and_never_meeting(tmp_path, capsys):
    n = 6
    C = np.zeros((n, n))
    C[np.arange(n), (np.arange(n) + 1) % n] = 1
    np.save(tmp_path / "e.npy", C)
    np.save(tmp_path / "p.npy", C.T)
    rc = main(["evaluate", "--graph", "ring:6", "--pursuer", str(tmp_path / "p.npy"),
               "--evader", str(tmp_path / "e.npy"), "--pi-p", "uniform", "--pi-e", "uniform",
               "--json"])
    out = json.loads(capsys.readouterr().out)
    assert rc == 0 and out["mean_meeting_time_is_infinite"] and out["never_meet_pairs"] == 18


def test_cli_errors_are_clean(capsys):
    assert main(["evaluate", "--graph", "grid:3x3", "--evader", "nope"]) == 2
    assert "unknown chain model" in capsys.readouterr().err
    assert main(["evaluate", "--graph", "ring:5", "--evader", "identity"]) == 2
    assert "not unique" in capsys.readouterr().err


def test_cli_unreadable_matrix_files_are_clear_errors(tmp_path, capsys):
    """A chain or distribution file that does not hold a numeric array (a bad cell, pickled
    objects, a missing file) is exit 2 with the file named, not NumPy's traceback."""
    bad_csv = tmp_path / "bad.csv"
    bad_csv.write_text("0.5,0.5\n0.5,abc\n")
    pickled = tmp_path / "obj.npy"
    np.save(pickled, np.array([{"a": 1}], dtype=object), allow_pickle=True)
    cases = [(["--pursuer", str(bad_csv), "--evader", "rw"], "bad.csv", "abc"),
             (["--pursuer", "rw", "--evader", str(pickled)], "obj.npy", "allow_pickle"),
             (["--pursuer", "rw", "--evader", "rw", "--pi-p", str(tmp_path / "no.csv")],
              "no.csv", "not found")]
    for extra, name, reason in cases:
        assert main(["evaluate", "--graph", "ring:2", *extra]) == 2
        err = capsys.readouterr().err
        assert name in err and reason in err and "Traceback" not in err
    assert issubclass(mt.InvalidOptionError, ValueError)
