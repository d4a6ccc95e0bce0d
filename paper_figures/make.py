"""``meetingtime figures [--out DIR]``: every table and figure, with an index."""

from __future__ import annotations

import argparse
import json
import os
import sys
import time
from pathlib import Path

from meetingtime import InvalidOptionError

from .figures import (
    BUDGETS,
    best_known_panel,
    capture_curves,
    certificate,
    certificates_figure,
    fig1,
    grid_designs,
    grid_figures,
)
from .tables import write_tables

__all__ = ["load_chain", "make_all", "register"]

DEFAULT_OUT = Path("paper_figures/output")
BEST_KNOWN_20X20 = Path(__file__).with_name("data") / "best_known_20x20_rw.npz"
"""The edge variables of the best 20 x 20 pursuer against the RW evader that the global
search has found (``docs/search.md``), shipped with the figures."""


def _paper_exports() -> Path | None:
    """The results folder holding the paper suite's committed exports (``paper/bounds.csv``)
    in the source checkout (``None`` elsewhere)."""
    import meetingtime

    folder = Path(meetingtime.__file__).resolve().parents[1] / "bench" / "results"
    return folder if (folder / "paper" / "bounds.csv").exists() else None


def make_all(out: str | Path = DEFAULT_OUT, *, large_side: int = 6, budget: str = "quick",
             progress: bool = True) -> dict:
    """Write every output into ``out``; returns ``{file: what it is}`` plus the checks.

    ``budget``: a key of :data:`paper_figures.figures.BUDGETS` (the starts of every design
    and the bound methods that label it)."""
    if budget not in BUDGETS:
        raise InvalidOptionError(f"unknown budget {budget!r}; use one of {sorted(BUDGETS)}")
    spend = BUDGETS[budget]
    starts = spend["starts"]
    out = Path(out)
    try:
        out.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise InvalidOptionError(f"cannot write the figures into {str(out)!r}: "
                                 f"{exc.strerror}") from None
    if not os.access(out, os.W_OK):
        raise InvalidOptionError(f"cannot write the figures into {str(out)!r}: "
                                 "permission denied")
    t0 = time.perf_counter()
    index: dict[str, str] = {}

    def say(msg):
        if progress:
            print(f"[{time.perf_counter() - t0:6.1f} s] {msg}", file=sys.stderr, flush=True)

    f1 = fig1(out)
    for f in f1["files"]:
        index[f] = "Fig. 1: two-node example, Kronecker graphs and meeting-time matrices"
    say("Fig. 1")
    tabs = write_tables(out, starts, spend["bounds"])
    for key, what in (("table1_ring", "Table I (ring graphs)"),
                      ("table2_complete", "Table II (complete graphs)")):
        index[f"{key}.md"] = what + ", Markdown, with the lemma checks"
        index[f"{key}.tex"] = what + ", LaTeX (booktabs)"
    say("Tables I-II")
    d3 = grid_designs(3, starts=starts, bounds=spend["bounds"])
    for f in grid_figures(d3, out, 3):
        n = {"rw": "Fig. 2", "entropy": "Fig. 3", "fast": "Fig. 4"}[f.split("_")[2].split(".")[0]]
        index[f] = f"{n}: 3 x 3 grid, evader chain and designed pursuer, labelled"
    for f in capture_curves(d3, out, 3):
        index[f] = "beyond the paper: capture probability P(T <= t), 3 x 3 grid, designed vs RW"
    say("Figs. 2-4 and capture curves")
    dl = grid_designs(large_side, starts=spend["large_starts"], bounds=("union", "hunter"))
    for f in grid_figures(dl, out, large_side):
        index[f] = f"beyond the paper: {large_side} x {large_side} grid designs, labelled"
    for f in capture_curves(dl, out, large_side, horizon=200, reversible="mirror"):
        index[f] = (f"beyond the paper: capture probability, {large_side} x {large_side} grid, "
                    "designed vs RW vs best reversible pursuer")
    say(f"{large_side} x {large_side} grid")
    big = _best_known_20x20(out, index)
    say("20 x 20 best-known design")
    exports = _paper_exports()
    if exports is not None:
        for f in certificates_figure(exports, out):
            index[f] = ("the certificates: every bound method's lower bound / best known, per "
                        "paper instance (from the paper suite's committed exports)")
        say("certificates")
    summary = {
        "tables": {k: [_table_row(r, out) for r in rows] for k, rows in tabs.items()},
        "grids": {str(side): [_design_summary(d, out, side) for d in ds]
                  for side, ds in ((3, d3), (large_side, dl))},
        "grid20x20": big,
        "budget": {"name": budget, **spend},
        "seconds": time.perf_counter() - t0,
    }
    (out / "summary.json").write_text(json.dumps(summary, indent=1))
    index["summary.json"] = "every derived answer, objective and check, as JSON"
    (out / "index.json").write_text(json.dumps(index, indent=1))
    return {"index": index, **summary}


def _save_chain(path: Path, P) -> None:
    """A chain as its nonzero entries, one ``i,j,p_ij`` line each (``%.17g``: exact)."""
    import numpy as np

    path.parent.mkdir(exist_ok=True)
    i, j = np.nonzero(P)
    np.savetxt(path, np.column_stack([i, j, P[i, j]]), delimiter=",", fmt=("%d", "%d", "%.17g"),
               header="i,j,p_ij", comments="")


def load_chain(path: str | Path, n: int):
    """The ``n x n`` chain of a file written for ``summary.json`` (``chains/*.csv``)."""
    import numpy as np

    t = np.loadtxt(path, delimiter=",", skiprows=1, ndmin=2)
    P = np.zeros((n, n))
    P[t[:, 0].astype(int), t[:, 1].astype(int)] = t[:, 2]
    return P


def _best_known_20x20(out: Path, index: dict) -> dict:
    """The 20 x 20 panel of the best-known design, with its certificate (union, Hunter)."""
    import numpy as np
    from meetingtime.solvers import build_problem

    prob = build_problem("grid:20x20", "rw")
    P = prob.to_matrix(np.load(BEST_KNOWN_20X20)["x"])
    cert = certificate(prob, P, ("union", "hunter"))
    found_by = "the global search's best known"
    for f in best_known_panel(prob, P, cert, out, "grid20x20_rw_best_known", found_by):
        index[f] = "beyond the paper: the 20 x 20 grid's best-known pursuer vs the RW evader"
    _save_chain(out / "chains" / "grid20x20_rw_pursuer.csv", P)
    return {"evader": "rw", "graph": "grid:20x20", "chain": "chains/grid20x20_rw_pursuer.csv",
            "found_by": found_by, **cert}


def _table_row(r: dict, out: Path) -> dict:
    """A row of Tables I–II in ``summary.json``, with the file of its optimal chain."""
    name = f"{r['graph']}{r['n']}_{r['evader']}_pursuer.csv"
    _save_chain(out / "chains" / name, r["P"])
    return {**{x: r[x] for x in ("graph", "n", "evader", "derived", "paper", "agrees",
                                 "objective", "checks", "lower_bound", "bound_method", "gap",
                                 "certified")}, "chain": f"chains/{name}"}


def _design_summary(d: dict, out: Path, side: int) -> dict:
    """A design's entry of ``summary.json``: what it is, how it was found, what is proved of
    it, and the file of its chain (``chains/``), so that every number can be recomputed."""

    name = f"grid{side}x{side}_{d['evader']}_pursuer.csv"
    _save_chain(out / "chains" / name, d["P"])
    return {"evader": d["evader"], "graph": f"grid:{side}x{side}", "chain": f"chains/{name}",
            "objective": d["objective"], "class": d["class"], "found_by": d["found_by"],
            **{k: d["certificate"][k] for k in ("lower_bound", "bound_method", "gap",
                                                "certified")},
            "rw_pursuer": d["rw_objective"], "stationary_pursuer": d["F_stationary"],
            "reversible_pursuer": d.get("reversible_objective"),
            "optimizer_missed": d["optimizer_missed"]}


def register(subparsers) -> None:
    p = subparsers.add_parser("figures", help="regenerate the paper's tables and figures")
    p.add_argument("--out", type=Path, default=DEFAULT_OUT)
    p.add_argument("--large-side", type=int, default=6,
                   help="side of the larger grid designed beyond the paper (default 6)")
    p.add_argument("--budget", choices=sorted(BUDGETS), default="quick",
                   help="quick (default, for CI): 6 SQP starts per instance, 8 on the larger "
                        "grid, union and Hunter bounds; full: 16 and 32 starts, and RLT")
    p.add_argument("-q", "--quiet", action="store_true")
    p.set_defaults(func=_cmd)


def _cmd(args: argparse.Namespace) -> int:
    res = make_all(args.out, large_side=args.large_side, budget=args.budget,
                   progress=not args.quiet)
    bad = [r for rows in res["tables"].values() for r in rows if not r["agrees"]]
    print(f"{len(res['index'])} files in {args.out} ({res['seconds']:.0f} s); "
          f"index: paper_figures/README.md")
    for r in bad:
        print(f"DISAGREES with the paper: {r['graph']} n={r['n']} {r['evader']}: "
              f"{r['derived']} vs {r['paper']}")
    return 0
