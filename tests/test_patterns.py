"""Structured starts (``solvers.patterns``) and the start library of basin hopping."""

from __future__ import annotations

import itertools
import re
import threading

import numpy as np
import pytest
from meetingtime.solvers.patterns import (
    annuli_compositions,
    annuli_start,
    annuli_starts,
    field_start,
    folded_compositions,
    folded_start,
    folded_starts,
    folded_successors,
    grid_side,
    pattern_starts,
)
from meetingtime.solvers.problems import build_problem
from test_parallel_starts import _recording_local  # (tests/ is on the path)

from meetingtime import InvalidChainError, InvalidOptionError, graphs


def _compositions_by_brute_force(rings: int, lo: int, hi: int) -> list[tuple[int, ...]]:
    """Every tuple of positive widths summing to ``rings`` whose bands are ``lo..hi`` wide
    except possibly the last, which may be narrower (an independent enumeration)."""
    out = []
    for cuts in itertools.product((False, True), repeat=rings - 1):  # a cut after ring i?
        ends = [i + 1 for i, cut in enumerate(cuts) if cut] + [rings]
        parts = tuple(np.diff([0, *ends]).tolist())
        if all(lo <= w <= hi for w in parts[:-1]) and parts[-1] <= hi:
            out.append(parts)
    return out


@pytest.mark.parametrize("k", [9, 12, 16, 20])
def test_the_compositions_are_all_band_splits_in_lexicographic_order(k):
    got = annuli_compositions(k)
    rings = (k + 1) // 2
    assert sorted(got) == sorted(_compositions_by_brute_force(rings, 3, 5))
    assert got == sorted(got, reverse=True)  # the widest first band first
    assert len(set(got)) == len(got)


def test_the_twenty_grid_has_ten_compositions_and_small_grids_one_band():
    assert annuli_compositions(20) == [(5, 5), (5, 4, 1), (5, 3, 2), (4, 5, 1), (4, 4, 2),
                                       (4, 3, 3), (3, 5, 2), (3, 4, 3), (3, 3, 4),
                                       (3, 3, 3, 1)]
    assert annuli_compositions(4) == [(2,)]  # no band of 3..5 rings fits: one band
    assert annuli_compositions(6, widths=(1, 2)) == [(2, 1), (1, 2), (1, 1, 1)]


@pytest.mark.parametrize("k, evader, parts", [(6, "rw", (3,)), (6, "rw", (1, 2)),
                                              (7, "entropy", (2, 2)), (8, "rw", (1, 1, 2))])
def test_an_annuli_start_is_feasible_with_every_edge_positive(k, evader, parts):
    prob = build_problem(f"grid:{k}x{k}", evader)
    x = annuli_start(prob, parts)
    P = prob.to_matrix(x)
    np.testing.assert_allclose(P.sum(1), 1.0, atol=1e-12)
    np.testing.assert_allclose(prob.pi_p @ P, prob.pi_p, atol=1e-12)
    assert np.all(P[~prob.adjacency] == 0) and np.all(P[prob.adjacency] > 0)
    assert prob.verify(P).feasible and np.isfinite(prob.objective(x))


def _dominant_step(P: np.ndarray, k: int, r: int, c: int) -> tuple[int, int]:
    i = r * k + c
    row = P[i].copy()
    row[i] = 0.0
    j = int(np.argmax(row))
    return j // k - r, j % k - c


def test_the_bands_circulate_in_alternating_directions():
    """6 x 6 with bands (1, 2): the boundary ring counter-clockwise (left along the top,
    down the left side, right along the bottom, up the right side), the two inner rings
    clockwise; checked in the middle of each side of the outer two rings and all around
    the innermost."""
    k = 6
    P = build_problem(f"grid:{k}x{k}", "entropy").to_matrix(
        annuli_start(build_problem(f"grid:{k}x{k}", "entropy"), (1, 2)))
    ccw = {"top": (0, -1), "left": (1, 0), "bottom": (0, 1), "right": (-1, 0)}
    for d in range(2):
        lo, hi = d, k - 1 - d
        mid = (lo + hi + 1) // 2
        sides = {"top": (lo, mid), "left": (mid - 1, lo), "bottom": (hi, mid - 1),
                 "right": (mid, hi)}
        sign = 1 if d == 0 else -1
        for side, (r, c) in sides.items():
            want = tuple(sign * v for v in ccw[side])
            assert _dominant_step(P, k, r, c) == want, (d, side)
    # the innermost ring, 2 x 2, clockwise: right, down, left, up
    for (r, c), step in {(2, 2): (0, 1), (2, 3): (1, 0), (3, 3): (0, -1),
                         (3, 2): (-1, 0)}.items():
        assert _dominant_step(P, k, r, c) == step, (r, c)
    # balanced flows: the weight on the ring's successor stays dominant after balancing
    assert np.all(P.max(1) > 0.5)


def test_annuli_start_errors_and_grid_detection():
    prob = build_problem("grid:6x6", "rw")
    with pytest.raises(InvalidOptionError, match="summing to the 3 rings"):
        annuli_start(prob, (2, 2))
    with pytest.raises(InvalidOptionError, match="positive band widths"):
        annuli_start(prob, (4, -1))
    with pytest.raises(InvalidOptionError, match=r"weight must lie in \(0, 1\)"):
        annuli_start(prob, (3,), weight=1.0)
    ring = build_problem("ring:9", "rw")
    with pytest.raises(InvalidOptionError, match="square k x k grid"):
        annuli_start(ring, (1,))
    with pytest.raises(InvalidOptionError, match="square k x k grid"):
        annuli_starts(build_problem("grid:3x4", "rw"))
    with pytest.raises(InvalidOptionError, match="unknown start pattern 'spiral'"):
        pattern_starts(prob, "spiral")
    assert grid_side(graphs.grid(5, 5)) == 5 and grid_side(graphs.grid(3, 4)) is None
    assert grid_side(graphs.ring(9)) is None and grid_side(graphs.complete(4)) is None
    assert issubclass(InvalidOptionError, ValueError)


def test_a_field_start_on_a_tour_of_the_ring_is_the_closed_form_chain():
    """On the ring of n nodes (self-loops, so every node has 3 neighbours and the RW's
    ``π`` is uniform) a chain whose field is the tour ``u -> u + 1`` gives a doubly
    stochastic start before balancing: ``ω + (1 - ω)/3`` forward, ``(1 - ω)/3`` back and
    on the self-loop, which balancing must leave as it is."""
    n, w = 7, 0.7
    prob = build_problem(f"ring:{n}", "rw")
    tour = np.roll(np.eye(n), 1, axis=1)  # P[u, u + 1] = 1
    P = 0.6 * tour + 0.4 * prob.to_matrix(prob.random_feasible(0))
    assert np.array_equal(P.argmax(axis=1), (np.arange(n) + 1) % n)
    expected = np.where(graphs.ring(n), (1 - w) / 3, 0.0) + w * tour
    assert np.allclose(prob.to_matrix(field_start(prob, P, w)), expected, atol=1e-12)


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_a_field_start_depends_on_the_field_only_and_is_feasible(seed):
    """Two chains with the same most likely successor at every node give the same start,
    bit for bit; the start is a feasible pursuer (``problem.verify``) with every edge
    positive; and its own field is the chain's at nodes where ``ω`` dominates."""
    prob = build_problem("grid:5x5", "rw")
    P = prob.to_matrix(prob.random_feasible(seed))
    sigma = P.argmax(axis=1)
    one_hot = np.zeros_like(P)
    one_hot[np.arange(prob.n), sigma] = 1.0
    Q = 0.5 * one_hot + 0.5 * np.where(prob.adjacency, 1.0, 0.0) / prob.adjacency.sum(1)[:, None]
    assert np.array_equal(Q.argmax(axis=1), sigma)
    x, y = field_start(prob, P), field_start(prob, Q)
    assert np.array_equal(x, y)
    v = prob.verify(prob.to_matrix(x))
    assert v.feasible and np.all(x > 0)
    assert np.mean(prob.to_matrix(x).argmax(axis=1) == sigma) > 0.9


def test_field_start_rejects_a_matrix_that_is_not_a_chain_of_the_graph():
    prob = build_problem("grid:3x3", "rw")
    P = prob.to_matrix(prob.random_feasible(0))
    with pytest.raises(InvalidChainError, match="not 9 x 9"):
        field_start(prob, P[:4, :4])
    off = P.copy()
    off[0, 8] = 0.1  # (node 0 and node 8 are not neighbours)
    off[0] /= off[0].sum()
    with pytest.raises(InvalidChainError, match="is not an edge of the graph"):
        field_start(prob, off)
    with pytest.raises(InvalidOptionError, match="weight must lie in"):
        field_start(prob, P, 1.0)


def _cycle_lengths(sigma: np.ndarray) -> list[int]:
    seen, out = np.zeros(sigma.size, bool), []
    for u in range(sigma.size):
        length, x = 0, u
        while not seen[x]:
            seen[x], x, length = True, sigma[x], length + 1
        if length:
            out.append(length)
    return sorted(out)


@pytest.mark.parametrize("k", range(4, 26, 2))
def test_the_folded_successors_cover_the_grid_by_one_cycle_per_lane(k):
    """Each successor is a grid neighbour (never the node itself), every node has one
    predecessor, and the cycles are the ``w`` folded lanes plus the ``m`` inner rings, or
    the ``w`` lanes alone once the tongues have taken the inner rings in."""
    A = graphs.grid(k, k)
    np.fill_diagonal(A, False)
    assert folded_compositions(k)
    for parts in folded_compositions(k):
        w, m = parts[0], (parts[2] if len(parts) == 3 else 0)
        for tongues in (False, True) if 1 <= m <= w else (False,):
            sigma = folded_successors(k, parts, tongues)
            assert np.all(A[np.arange(k * k), sigma]), (parts, tongues)
            assert np.array_equal(np.sort(sigma), np.arange(k * k))
            assert len(_cycle_lengths(sigma)) == w + (0 if tongues else m)


def test_the_folded_start_with_tongues_has_the_field_of_the_best_known_20x20_chain():
    """The best known 20 x 20 minimum (found by the ten-minute searches of
    ``bench/results/annuli_20x20/fast/``) has the direction field of the folded start
    ``(4, 4, 2)`` with tongues at every node: four cycles of 84, 92, 108 and 116 nodes."""
    from pathlib import Path

    from meetingtime.solvers.relink import direction_field

    path = Path(__file__).parents[1] / "bench/results/best_known_20x20/combined_1223_20x20_rw.csv"
    field = direction_field(np.loadtxt(path, delimiter=","))
    sigma = folded_successors(20, (4, 4, 2), tongues=True)
    assert np.array_equal(field, sigma)
    assert _cycle_lengths(sigma) == [84, 92, 108, 116]
    assert not np.array_equal(folded_successors(20, (4, 4, 2)), sigma)


def test_the_folded_library_and_its_errors():
    prob = build_problem("grid:20x20", "rw")
    library = folded_starts(prob)
    assert [label for label, _ in library] == ["folded:5-5", "folded:4-4-2",
                                               "folded-tongues:4-4-2"]
    for _, x in library:
        v = prob.verify(prob.to_matrix(x))
        assert v.feasible and np.all(x > 0)
    assert folded_compositions(9) == [] and folded_compositions(12) == [(3, 3), (2, 2, 2)]
    for k, parts, tongues, message in ((9, (2, 2, 1), False, "even grid side"),
                                       (20, (4, 3, 3), False, "(w, w) or (w, w, m)"),
                                       (20, (3, 3, 3, 1), False, "(w, w) or (w, w, m)"),
                                       (20, (5, 5), True, "1 to w = 5 rings"),
                                       (20, (4, 4, 3), False, "summing to the 10 rings")):
        with pytest.raises(InvalidOptionError, match=re.escape(message)):
            folded_successors(k, parts, tongues)
    with pytest.raises(InvalidOptionError, match="even grid side"):
        folded_starts(build_problem("grid:9x9", "rw"))
    with pytest.raises(InvalidOptionError, match="square k x k grid"):
        folded_start(build_problem("ring:8", "rw"), (1, 1))


def test_library_moves_take_the_library_first_then_the_move_and_put_back():
    from meetingtime.solvers.hopping import LibraryMoves

    calls = []

    def move(x):
        calls.append(1)
        return x + 1.0

    lib = [("a", np.zeros(2)), ("b", np.ones(2))]
    step = LibraryMoves(lib, move)
    np.testing.assert_array_equal(step(np.full(2, 5.0)), np.zeros(2))
    assert step.current == "a" and not calls
    step.put_back()  # "a" again next
    assert step.current is None
    assert step(np.zeros(2)).tolist() == [0.0, 0.0] and step.current == "a"
    assert step(np.zeros(2)).tolist() == [1.0, 1.0] and step.current == "b"
    assert step(np.full(2, 5.0)).tolist() == [6.0, 6.0] and step.current is None
    assert calls == [1]


PROB4 = build_problem("grid:4x4", "rw")


def test_basin_hopping_solves_from_the_library_first_then_perturbs():
    from meetingtime.solvers.hopping import basin_hopping

    lib = [("L0", PROB4.random_feasible(11)), ("L1", PROB4.random_feasible(12))]
    local, given = _recording_local(PROB4, [10.0, 9.0, 12.0, 8.0])
    res = basin_hopping(PROB4, local, PROB4.random_feasible(1), hops=3, alpha=1.0, seed=0,
                        library=lib)
    hist = res.extras["hopping"]["history"]
    assert [h.get("library") for h in hist] == [None, "L0", "L1", None]
    np.testing.assert_array_equal(given[1], lib[0][1])
    np.testing.assert_array_equal(given[2], lib[1][1])
    assert [h["accepted"] for h in hist[1:]] == [True, False, True]
    # the hop after the library is the run's first perturbation without a library
    local2, given2 = _recording_local(PROB4, [10.0, 8.0])
    basin_hopping(PROB4, local2, PROB4.random_feasible(1), hops=1, alpha=1.0, seed=0)
    np.testing.assert_array_equal(given[3], given2[1])


def test_a_library_chain_waits_while_the_shared_minimum_is_adopted():
    """The store holds a lower minimum at the first hop: that hop solves from the store's
    chain, and the library's chain is solved at the next hop instead of being lost."""
    from meetingtime.solvers.hopping import SharedIncumbent, basin_hopping

    share = SharedIncumbent({}, threading.Lock())
    marker = PROB4.random_feasible(7)
    share.offer(5.0, marker)
    lib = [("L0", PROB4.random_feasible(11))]
    local, given = _recording_local(PROB4, [10.0, 5.0, 6.0])
    res = basin_hopping(PROB4, local, PROB4.random_feasible(1), hops=2, alpha=1.0, seed=0,
                        share=share, library=lib)
    hist = res.extras["hopping"]["history"]
    assert [bool(h.get("adopted")) for h in hist] == [False, True, False]
    assert [h.get("library") for h in hist] == [None, None, "L0"]
    np.testing.assert_array_equal(given[1], marker)
    np.testing.assert_array_equal(given[2], lib[0][1])


def test_design_pursuer_deals_the_library_out_to_the_starts():
    """9 x 9: compositions (5,), (4, 1), (3, 2); two starts take the first two, and the
    third is start 0's first restart (start 1 has none left)."""
    from meetingtime.solvers import design_pursuer

    prob = build_problem("grid:9x9", "rw")
    res = design_pursuer(prob, method="sqp", qp_solver="daqp", starts=2, hops=1,
                         hop_alpha=1.0, patterns="annuli", tol=1e-6)
    s0, s1 = res.extras["starts"]
    assert (s0["start"], s1["start"]) == ("annuli:5", "annuli:4-1")
    assert [lab for lab, _ in s0["library"]] == ["annuli:3-2"] and "library" not in s1
    assert res.verification.feasible
    assert s0["library"][0][1] >= res.objective - 1e-9 * res.objective
    # without hopping only the first ``starts`` chains run
    plain = design_pursuer(prob, method="sqp", qp_solver="daqp", starts=1, patterns="annuli",
                           tol=1e-6)
    assert [s["start"] for s in plain.extras["starts"]] == ["annuli:5"]
    with pytest.raises(InvalidOptionError, match="square k x k grid"):
        design_pursuer(build_problem("ring:6", "rw"), patterns="annuli")


def test_cli_and_bench_plan_take_the_annuli_starts(capsys):
    import argparse

    from meetingtime.bench.hopping import _label, _plan, patterns_of

    from meetingtime.cli import main

    assert main(["design", "--graph", "grid:6x6", "--method", "sqp", "--qp-solver", "daqp",
                 "--patterns", "annuli", "--json"]) == 0
    import json

    out = json.loads(capsys.readouterr().out)
    assert out["starts"][0]["start"] == "annuli:3" and out["feasible"]
    with pytest.raises(SystemExit):
        main(["design", "--graph", "grid:6x6", "--patterns", "spiral"])
    assert main(["design", "--graph", "ring:6", "--patterns", "annuli"]) == 2
    assert "square k x k grid" in capsys.readouterr().err
    assert patterns_of("sqp-lbfgs@annuli") == ("sqp-lbfgs", "annuli")
    assert patterns_of("sqp") == ("sqp", None)
    (cfg,) = _plan("sqp-lbfgs@annuli/piqp*2:1+0.02/15/4+0.5/15!0/1e-3/polish")
    assert cfg[0] == "sqp-lbfgs@annuli" and cfg[1] == "piqp" and cfg[7] == 2
    with pytest.raises(argparse.ArgumentTypeError, match="unknown start library 'spiral'"):
        _plan("sqp@spiral/daqp:1")
    label = _label({"method": "sqp-lbfgs@annuli", "qp_solver": "piqp", "workers": 2,
                    "share": False, "alpha": 1.0, "radius": None, "intensify": None,
                    "polish_gap": 0.0, "cutoff": None})
    assert label.startswith("sqp-lbfgs (piqp) from the annuli starts")


def test_bench_basins_runs_the_library_one_chain_per_process(tmp_path):
    """9 x 9 has three annuli chains: three runs (not --starts), labelled by their bands,
    each the local minimum of a plain solve from that chain."""
    from meetingtime.bench.basins import PLAN, run_basins, write_report
    from meetingtime.solvers import design_pursuer

    assert ("sqp-lbfgs@annuli", "piqp", 30) in PLAN
    rows = run_basins(sides=(9,), n_starts=20, time_limit=120, progress=False,
                      methods={"sqp-lbfgs@annuli"})
    assert [r["start"] for r in rows] == ["annuli:5", "annuli:4-1", "annuli:3-2"]
    assert all(r["status"] == "ok" and r["feasible"] for r in rows)
    prob = build_problem("grid:9x9", "rw")
    direct = design_pursuer(prob, method="sqp-lbfgs", qp_solver="piqp",
                            x0=annuli_start(prob, (4, 1)), tol=1e-8)
    assert float(rows[1]["objective"]) == pytest.approx(direct.objective, rel=1e-6)
    write_report(rows, tmp_path, 120.0, 20)
    assert "| 9x9 | annuli:4-1 |" in (tmp_path / "basins.md").read_text()


@pytest.mark.parametrize("name, quoted", [
    ("best_known_20x20/annuli_polish_20x20_rw.csv", 477.3578741386),
    ("best_known_20x20/annuli442_20x20_rw.csv", 479.6803707147),
    ("floor_20x20/chains/20x20_hop21.csv", 477.3564541451),
    ("best_known_20x20/floor1200_20x20_rw.csv", 477.3550465369),
    ("annuli_20x20/merge/chains/20x20_3e932b00_3.csv", 477.3550464958),
    ("best_known_20x20/combined_20x20_rw.csv", 477.3519866384),
    ("annuli_20x20/combined/chains/20x20_a245c2ee_3.csv", 477.3519866384),
    ("best_known_20x20/combined_1223_20x20_rw.csv", 477.3506000768),
    ("annuli_20x20/fast/chains/20x20_a245c2ee_3.csv", 477.3506000768),
    ("best_known_20x20/field/walk/chains/20x20_bffee210_0.csv", 477.3505996897),
    ("best_known_20x20/field/walk/chains/20x20_bffee210_1.csv", 477.3505998894),
    ("annuli_20x20/folded/chains/20x20_60f2ece6_4.csv", 477.3506007767),
    ("best_known_20x20/field/deepest_field_20x20_rw.csv", 477.3666080498),
    ("annuli_20x20/mixtiers/chains/20x20_87835835_5.csv", 477.3563850558),
    ("floor_20x20/stalled_20x20_rw.csv", 477.3677764398)])
def test_the_committed_annuli_chains_are_feasible_with_the_objectives_quoted(name, quoted):
    """``bench/results/best_known_20x20/best_known.md``, ``bench/results/floor_20x20/`` and
    the README quote these."""
    from pathlib import Path

    path = Path(__file__).parents[1] / "bench/results" / name
    P = np.loadtxt(path, delimiter=",")
    v = build_problem("grid:20x20", "rw").verify(P)
    assert v.feasible, v.residuals
    assert max(v.residuals.values()) < 1e-12
    assert v.objective == pytest.approx(quoted, abs=5e-10)


def test_a_library_solve_is_never_cut_but_the_hops_after_it_are():
    """``cutoff=(0, 1e-3)`` cuts every outer hop near the incumbent; the library's chains
    are restarts, solved to their end: the local method gets no cutoff for them."""
    from meetingtime.solvers.hopping import basin_hopping

    got = []
    local, _ = _recording_local(PROB4, [10.0, 9.0, 9.5, 9.7])

    def recording(x, limit, **cut):
        got.append(cut.get("cutoff"))
        return local(x, limit, **cut)

    lib = [("L0", PROB4.random_feasible(11)), ("L1", PROB4.random_feasible(12))]
    basin_hopping(PROB4, recording, PROB4.random_feasible(1), hops=3, alpha=0.02, radius=1,
                  seed=0, cutoff=(0.0, 1e-3), library=lib)
    assert got[:3] == [None, None, None]
    assert got[3] == (9.0, 1e-3)  # the first ball hop: cut above the incumbent 9
