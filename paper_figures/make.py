"""``meetingtime figures [--out DIR]``: every table and figure, with an index."""

from __future__ import annotations

import argparse
import json
import os
import sys
import time
from pathlib import Path

from meetingtime import InvalidOptionError

from .figures import capture_curves, fig1, grid_designs, grid_figures
from .tables import write_tables

__all__ = ["make_all", "register"]

DEFAULT_OUT = Path("paper_figures/output")


def make_all(out: str | Path = DEFAULT_OUT, *, large_side: int = 6, starts: int = 6,
             progress: bool = True) -> dict:
    """Write every output into ``out``; returns ``{file: what it is}`` plus the checks."""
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
    tabs = write_tables(out, starts)
    for key, what in (("table1_ring", "Table I (ring graphs)"),
                      ("table2_complete", "Table II (complete graphs)")):
        index[f"{key}.md"] = what + ", Markdown, with the lemma checks"
        index[f"{key}.tex"] = what + ", LaTeX"
    say("Tables I-II")
    d3 = grid_designs(3, starts=starts)
    for f in grid_figures(d3, out, 3):
        n = {"rw": "Fig. 2", "entropy": "Fig. 3", "fast": "Fig. 4"}[f.split("_")[2].split(".")[0]]
        index[f] = f"{n}: 3 x 3 grid, evader chain and optimal pursuer"
    for f in capture_curves(d3, out, 3):
        index[f] = "beyond the paper: capture probability P(T <= t), 3 x 3 grid, optimal vs RW"
    say("Figs. 2-4 and capture curves")
    dl = grid_designs(large_side, starts=2)
    for f in grid_figures(dl, out, large_side):
        index[f] = f"beyond the paper: {large_side} x {large_side} grid designs"
    for f in capture_curves(dl, out, large_side, horizon=200):
        index[f] = (f"beyond the paper: capture probability, {large_side} x {large_side} grid")
    say(f"{large_side} x {large_side} grid")
    summary = {
        "tables": {k: [{x: r[x] for x in ("graph", "n", "evader", "derived", "paper", "agrees",
                                          "objective", "checks")} for r in rows]
                   for k, rows in tabs.items()},
        "grids": {str(side): [{"evader": d["evader"], "objective": d["objective"],
                               "class": d["class"], "rw_pursuer": d["rw_objective"],
                               "stationary_pursuer": d["F_stationary"],
                               "optimizer_missed": d["optimizer_missed"]}
                              for d in ds] for side, ds in ((3, d3), (large_side, dl))},
        "seconds": time.perf_counter() - t0,
    }
    (out / "summary.json").write_text(json.dumps(summary, indent=1))
    index["summary.json"] = "every derived answer, objective and check, as JSON"
    (out / "index.json").write_text(json.dumps(index, indent=1))
    return {"index": index, **summary}


def register(subparsers) -> None:
    p = subparsers.add_parser("figures", help="regenerate the paper's tables and figures")
    p.add_argument("--out", type=Path, default=DEFAULT_OUT)
    p.add_argument("--large-side", type=int, default=6,
                   help="side of the larger grid designed beyond the paper (default 6)")
    p.add_argument("--starts", type=int, default=6, help="SQP starts per instance")
    p.add_argument("-q", "--quiet", action="store_true")
    p.set_defaults(func=_cmd)


def _cmd(args: argparse.Namespace) -> int:
    res = make_all(args.out, large_side=args.large_side, starts=args.starts,
                   progress=not args.quiet)
    bad = [r for rows in res["tables"].values() for r in rows if not r["agrees"]]
    print(f"{len(res['index'])} files in {args.out} ({res['seconds']:.0f} s); "
          f"index: paper_figures/README.md")
    for r in bad:
        print(f"DISAGREES with the paper: {r['graph']} n={r['n']} {r['evader']}: "
              f"{r['derived']} vs {r['paper']}")
    return 0
