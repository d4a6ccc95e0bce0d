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


# --- the doors of issue 54: each bad input is one line, exit 2, and nothing lost --------

def _one_line_error(capsys, argv, *expected):
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "Traceback" not in err, err
    for text in expected:
        assert text in err, err


def test_graph_files_that_cannot_be_read(tmp_path, capsys):
    bad = tmp_path / "bad.txt"
    bad.write_text("0 1\n1 x\n")
    three = tmp_path / "three.txt"
    three.write_text("0 1 2\n")
    _one_line_error(capsys, ["evaluate", "--graph", str(bad)], "line 2", "'1 x'")
    _one_line_error(capsys, ["evaluate", "--graph", str(three)], "line 1", "two integer")
    _one_line_error(capsys, ["evaluate", "--graph", str(tmp_path / "none.txt")],
                    "does not exist")
    _one_line_error(capsys, ["evaluate", "--graph", "ring:5", "--pursuer",
                             str(tmp_path / "none.npy")], "chain file", "does not exist")


def test_an_edge_list_and_a_csv_adjacency_give_the_same_graph(tmp_path):
    edges = tmp_path / "tri.txt"
    edges.write_text("0 1  # a comment\n1 2\n\n2 0\n")
    adj = tmp_path / "tri.csv"
    np.savetxt(adj, np.ones((3, 3)) - np.eye(3), delimiter=",")
    A = mt.graphs.parse_graph(str(edges))
    np.testing.assert_array_equal(A, mt.graphs.parse_graph(str(adj)))
    np.testing.assert_array_equal(A, mt.graphs.complete(3))


def test_a_malformed_suite_file_and_a_corrupt_store(tmp_path, capsys):
    suite = tmp_path / "s.json"
    suite.write_text('{"name": "x", "instances": [')
    _one_line_error(capsys, ["bench", "run", "--suite", str(suite), "--results",
                             str(tmp_path / "r")], "not valid json")
    store = tmp_path / "c" / "results.sqlite"
    store.parent.mkdir()
    store.write_bytes(b"not a database at all")
    _one_line_error(capsys, ["bench", "run", "--suite", "paper", "--instances", "ring5-rw",
                             "--methods", "sqp/daqp", "--results", str(store.parent)],
                    "cannot be used")
    assert store.read_bytes() == b"not a database at all"  # reported, never overwritten


def test_figures_into_an_unwritable_place(tmp_path, capsys):
    blocker = tmp_path / "file"
    blocker.write_text("")
    _one_line_error(capsys, ["figures", "--out", str(blocker / "sub")], "cannot write")


@pytest.mark.parametrize("argv, option", [
    (["design", "--starts", "0"], "--starts"), (["design", "--tol", "-1"], "--tol"),
    (["design", "--tol", "nan"], "--tol"), (["bound", "--time-limit", "-1"], "--time-limit"),
    (["bench", "run", "--jobs", "0"], "--jobs"), (["bench", "run", "--seeds", "abc"], "--seeds"),
])
def test_bad_values_are_refused_before_any_work(argv, option, capsys):
    with pytest.raises(SystemExit) as exc:
        main(argv)
    assert exc.value.code == 2
    assert f"argument {option}" in capsys.readouterr().err


@pytest.mark.parametrize("kw", [{"starts": 0}, {"starts": 1.5}, {"tol": -1.0},
                                {"tol": float("nan")}])
def test_design_pursuer_refuses_bad_counts_and_tolerances(kw):
    with pytest.raises(mt.InvalidOptionError):
        design_pursuer(build_problem("ring:5", "rw"), **kw)


def test_a_broken_pipe_ends_quietly(tmp_path):
    import subprocess
    import sys

    out = subprocess.run(
        f"{sys.executable} -m meetingtime.cli evaluate --graph grid:12x12 --full | head -1",
        shell=True, capture_output=True, text=True, timeout=300, cwd=tmp_path)
    assert out.stdout.startswith("graph grid:12x12")
    assert "Traceback" not in out.stderr and "BrokenPipe" not in out.stderr, out.stderr


@pytest.mark.parametrize("method", ["auto", "dense", "sparse", "krylov"])
def test_no_method_silently_ignores_a_misspelt_option(method):
    P = mt.random_walk(mt.graphs.ring(5))
    with pytest.raises(mt.InvalidOptionError, match="rtoll"):
        mt.meeting_times(P, P, method=method, rtoll=1e-3)
    np.testing.assert_allclose(mt.meeting_times(P, P, method=method, rtol=1e-12),
                               mt.meeting_times(P, P, method="dense"), rtol=1e-9)


def test_a_horizon_must_be_an_integer():
    P = mt.random_walk(mt.graphs.ring(5))
    with pytest.raises(mt.InvalidOptionError, match="horizon"):
        mt.capture_probability(P, P, horizon=2.5)


def test_the_reversible_sdp_refuses_what_would_not_fit_before_allocating():
    from meetingtime import relaxations as rx

    A = mt.graphs.grid(6, 6)
    P = mt.random_walk(A)
    pi = mt.stationary_distribution(P)
    with pytest.raises(mt.MemoryBudgetError, match="method='mirror'"):
        rx.best_reversible_pursuer(A, P, pi, pi)


# --- the inputs users have: networkx graphs, scipy.sparse, GraphML/GML --------------------

def test_a_networkx_graph_is_an_adjacency_everywhere():
    import networkx as nx

    from meetingtime import relaxations as rx

    G = nx.grid_2d_graph(3, 3)
    A = mt.graphs.from_networkx(G)
    np.testing.assert_array_equal(mt.random_walk(G), mt.random_walk(A))
    D = nx.DiGraph([(0, 1), (1, 2), (2, 0)])  # directed: one way round, self-loops added
    np.testing.assert_allclose(mt.random_walk(D), 0.5 * (np.eye(3) + np.roll(np.eye(3), 1, 1)))
    ev = rx.make_evader("entropy", G)
    np.testing.assert_allclose(ev.P, rx.make_evader("entropy", A).P)
    prob = mt.PursuerProblem(G, ev.P, ev.pi, ev.pi)
    assert prob.m == mt.PursuerProblem(A, ev.P, ev.pi, ev.pi).m


def test_scipy_sparse_adjacency_and_graphml_gml_files(tmp_path):
    import networkx as nx
    import scipy.sparse as sp

    A = mt.graphs.grid(3, 4)
    np.testing.assert_array_equal(mt.random_walk(sp.csr_array(A.astype(float))),
                                  mt.random_walk(A))
    G = nx.petersen_graph()
    nx.write_graphml(G, tmp_path / "p.graphml")
    nx.write_gml(G, tmp_path / "p.gml")
    for name in ("p.graphml", "p.gml"):
        np.testing.assert_array_equal(mt.graphs.parse_graph(str(tmp_path / name)),
                                      mt.graphs.from_networkx(G))
    (tmp_path / "bad.graphml").write_text("<graphml><oops")
    with pytest.raises(mt.GraphError, match="not valid graphml"):
        mt.graphs.parse_graph(str(tmp_path / "bad.graphml"))


# --- maps: occupancy grids ---------------------------------------------------------------

def test_the_example_map_is_its_free_cells_four_connected():
    office = mt.graphs.read_map(mt.graphs.EXAMPLE_MAP)
    free = office.free
    assert office.adjacency.shape == (free.sum(), free.sum()) == (79, 79)
    A = office.adjacency & ~np.eye(79, dtype=bool)
    for k, (r, c) in enumerate(office.cells):  # each node: its free 4-neighbours
        nbrs = {(r + dr, c + dc) for dr, dc in ((0, 1), (1, 0), (0, -1), (-1, 0))
                if free[r + dr, c + dc]}
        assert {tuple(office.cells[j]) for j in np.flatnonzero(A[k])} == nbrs
    np.testing.assert_array_equal(office.positions, np.column_stack(
        [office.cells[:, 1], -office.cells[:, 0]]))
    assert mt.graphs.is_strongly_connected(office.adjacency)


def test_eight_connected_maps_do_not_cut_a_walls_corner(tmp_path):
    from PIL import Image

    img = np.array([[255, 0], [255, 255]], dtype=np.uint8)  # a wall at the top right
    Image.fromarray(img).save(tmp_path / "m.png")
    four = mt.graphs.read_map(tmp_path / "m.png").adjacency
    eight = mt.graphs.read_map(tmp_path / "m.png", connectivity=8).adjacency
    # (0,0)-(1,1) would cut the wall's corner at (0,1): no diagonal, as 4-connected
    assert four.sum() == eight.sum() == 3 + 4
    Image.fromarray(np.array([[255, 0], [0, 255]], dtype=np.uint8)).save(tmp_path / "d.png")
    assert not mt.graphs.read_map(tmp_path / "d.png", connectivity=8).adjacency[0, 1]
    Image.fromarray(np.full((2, 2), 255, dtype=np.uint8)).save(tmp_path / "open.png")
    full = mt.graphs.read_map(tmp_path / "open.png", connectivity=8).adjacency
    assert full.all()  # an open 2 x 2: both diagonals


def test_a_png_of_the_example_map_and_the_map_spec_give_the_same_graph(tmp_path):
    from PIL import Image

    office = mt.graphs.read_map(mt.graphs.EXAMPLE_MAP)
    Image.open(mt.graphs.EXAMPLE_MAP).save(tmp_path / "office.png")
    np.testing.assert_array_equal(mt.graphs.read_map(tmp_path / "office.png").adjacency,
                                  office.adjacency)
    np.testing.assert_array_equal(mt.graphs.parse_graph(f"map:{mt.graphs.EXAMPLE_MAP}"),
                                  office.adjacency)
    eight = mt.graphs.parse_graph(f"map:{mt.graphs.EXAMPLE_MAP}:8")
    assert eight.sum() > office.adjacency.sum()


def test_maps_that_cannot_be_read(tmp_path):
    (tmp_path / "x.png").write_text("not an image")
    for spec, text in ((tmp_path / "x.png", "not a PGM/PNG"), (tmp_path / "y.pgm", "exist")):
        with pytest.raises(mt.GraphError, match=text):
            mt.graphs.read_map(spec)
    with pytest.raises(mt.GraphError, match="connectivity"):
        mt.graphs.read_map(mt.graphs.EXAMPLE_MAP, connectivity=6)


def test_a_pursuer_designed_on_a_map_beats_a_random_walk(capsys):
    assert main(["design", "--graph", f"map:{mt.graphs.EXAMPLE_MAP}", "--evader", "rw",
                 "--qp-solver", "daqp", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    P = mt.random_walk(mt.graphs.read_map(mt.graphs.EXAMPLE_MAP).adjacency)
    assert out["feasible"] and out["objective"] < 0.5 * mt.mean_meeting_time(P, P)


def test_every_option_of_every_subcommand_has_help_with_its_default():
    import argparse

    from meetingtime.cli import build_parser

    def parsers(p, path):
        yield path, p
        for a in p._actions:
            if isinstance(a, argparse._SubParsersAction):
                for name, sub in a.choices.items():
                    yield from parsers(sub, [*path, name])

    checked = 0
    skip = (argparse._HelpAction, argparse._VersionAction)
    for path, p in parsers(build_parser(), ["meetingtime"]):
        fmt = p.formatter_class(prog=p.prog)
        for a in p._actions:
            if not a.option_strings or isinstance(a, skip):
                continue
            where = f"{' '.join(path)} {a.option_strings[-1]}"
            assert a.help, f"{where} has no help"
            if a.default not in (None, False):
                assert "default" in fmt._get_help_string(a).lower(), f"{where}: no default"
            checked += 1
    assert checked > 150


def test_design_reports_its_starts_and_hops_to_a_listener():
    from meetingtime.progress import listening

    events = []
    with listening(lambda event, info: events.append((event, info))):
        res = design_pursuer(build_problem("grid:3x3", "rw"), starts=3, hops=2, seed=0,
                             time_limit=60)
    starts = [i for e, i in events if e == "start"]
    assert [s["index"] for s in starts] == [0, 1, 2] and starts[-1]["total"] == 3
    assert starts[-1]["best"] == pytest.approx(res.objective)
    assert sum(e == "hop" for e, _ in events) >= 3 * 2
    events.clear()
    design_pursuer(build_problem("grid:3x3", "rw"), starts=2)  # nobody listening now
    assert events == []


def test_design_prints_no_progress_when_stderr_is_not_a_terminal(capsys):
    assert main(["design", "--graph", "grid:3x3", "--starts", "2"]) == 0
    assert capsys.readouterr().err == ""


def test_the_global_solve_reports_its_dual_bound_and_gap():
    pytest.importorskip("pyscipopt")
    from meetingtime.relaxations import lower_bound

    from meetingtime.progress import listening

    events = []
    with listening(lambda event, info: events.append((event, info))):
        res = lower_bound(build_problem("ring:5", "rw"), method="scip", time_limit=10)
    bounds = [i for e, i in events if e == "bound"]
    assert bounds, "no progress from SCIP"
    assert all(b["dual"] <= b["primal"] + 1e-9 for b in bounds)
    assert bounds[-1]["dual"] <= res.lower_bound + 1e-6


@pytest.mark.parametrize("method, option", [("union", "tim_limit"), ("hunter", "verbose"),
                                            ("scip", "gapp")])
def test_no_bound_method_silently_ignores_a_misspelt_option(method, option):
    from meetingtime.relaxations import lower_bound

    with pytest.raises(mt.InvalidOptionError, match=option):
        lower_bound(build_problem("ring:5", "rw"), method=method, **{option: 1})
