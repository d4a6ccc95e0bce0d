r"""``meetingtime bench workers``: what ``design_pursuer(..., workers=2)`` costs on two cores.

On each grid ``k x k`` (vs the RW evader) the same work — replicate ``r``'s start
(``solvers.starting_points(problem, 10, seed=0)[r]``, as in ``bench hopping``) and ``H``
restarts (``hops=H, hop_alpha=1``, hop seed ``(r, 0)``), no time limit, so that every
mode makes the very same local solves — runs three ways, each job in a process of its own:

* ``alone``: one call, nothing else running;
* ``side by side``: two such calls at once, in two processes (what ``bench hopping
  --workers 2`` does with two replicates);
* ``workers=2``: one call with ``starts=2, workers=2``: start 0 is the same work, start 1
  (the next starting point, hop seed ``(r, 1)``) runs beside it in the second worker.

The report gives the seconds of the start-0 work in each mode (a slowdown against
``alone`` is the cost of sharing the machine or of running in a worker), the seconds
from the call to start 0's beginning in its worker (process start-up and imports), and
the throughput, local solves per second of wall time.
"""

from __future__ import annotations

import argparse
import math
import statistics
import time
from concurrent.futures import ThreadPoolExecutor
from datetime import UTC, datetime
from pathlib import Path

from ._report import (
    commit,
    grid_sides,
    machine,
    read_start_rows,
    run_row,
    run_sweep,
    write_csv,
)
from .isolate import forkserver_context
from .kinds import warm_up

__all__ = ["run_workers", "summarise"]

MODES = ("alone", "side by side", "workers=2")
CSV_KEYS = ["grid", "mode", "copy", "index", "hops", "status", "call_seconds",
            "start0_seconds", "start0_began", "solves", "objective", "wall_seconds", "error"]


def _job(k: int, replicate: int, hops: int, workers: int) -> dict:
    from meetingtime.solvers import design_pursuer, starting_points
    from meetingtime.solvers.problems import build_problem

    warm_up("sqp", qp_solver="daqp")
    prob = build_problem(f"grid:{k}x{k}", "rw")
    _, x0 = starting_points(prob, 10, seed=0)[replicate]
    t = time.perf_counter()
    res = design_pursuer(prob, method="sqp", qp_solver="daqp", x0=x0, starts=workers,
                         workers=workers, seed=replicate, hops=hops, hop_alpha=1.0, tol=1e-8)
    call = time.perf_counter() - t
    s0 = res.extras["starts"][0]
    return {"call_seconds": call, "start0_seconds": s0["seconds"], "start0_began": s0["began"],
            "solves": sum(s.get("hops", 0) + 1 for s in res.extras["starts"]),
            "objective": s0["objective"]}


def run_workers(sides=(6, 10), hops: int = 25, replicate: int = 2, progress: bool = True,
                checkpoint: Path | None = None) -> list[dict]:
    """One row per (grid, mode, copy): the modes in turn, never two modes at once."""
    ctx = forkserver_context()
    rows: list[dict] = []

    def one(k, mode, copy):
        w = 2 if mode == "workers=2" else 1
        row = run_row(_job, k, replicate, hops, w,
                      key={"grid": f"{k}x{k}", "mode": mode, "copy": copy,
                           "index": replicate, "hops": hops},
                      time_limit=3600, context=ctx, rows=rows, checkpoint=checkpoint,
                      csv_keys=CSV_KEYS)
        if progress:
            print(f"{row['grid']:6s} {mode:12s} {copy} {row['status']:7s} "
                  f"start 0 {row.get('start0_seconds', math.nan):8.2f} s  call "
                  f"{row.get('call_seconds', math.nan):8.2f} s", flush=True)

    for k in sides:
        one(k, "alone", 0)
        with ThreadPoolExecutor(max_workers=2) as pool:
            list(pool.map(lambda c, k=k: one(k, "side by side", c), (0, 1)))
        one(k, "workers=2", 0)
    return sorted(rows, key=lambda r: (int(r["grid"].split("x")[0]), MODES.index(r["mode"]),
                                       int(r["copy"])))


def summarise(rows: list[dict]) -> list[dict]:
    """Per grid: start-0 seconds per mode, slowdowns against ``alone``, the workers'
    start-up, throughput (local solves per second of wall time) per mode."""
    out = []
    for grid in dict.fromkeys(r["grid"] for r in rows):
        by = {m: [r for r in rows if r["grid"] == grid and r["mode"] == m
                  and r["status"] == "ok"] for m in MODES}
        if not all(by.values()):
            out.append({"grid": grid, "complete": False})
            continue
        alone, pair, par = by["alone"][0], by["side by side"], by["workers=2"][0]
        s_pair = statistics.fmean(float(r["start0_seconds"]) for r in pair)
        out.append({
            "grid": grid, "complete": True, "hops": int(alone["hops"]),
            "alone": float(alone["start0_seconds"]), "pair": s_pair,
            "worker": float(par["start0_seconds"]), "began": float(par["start0_began"]),
            "call": float(par["call_seconds"]),
            "same": all(abs(float(r["objective"]) - float(alone["objective"]))
                        <= 1e-9 * abs(float(alone["objective"])) for r in (*pair, par)),
            "rate_alone": float(alone["solves"]) / float(alone["call_seconds"]),
            "rate_pair": sum(float(r["solves"]) for r in pair)
            / max(float(r["call_seconds"]) for r in pair),
            "rate_workers": float(par["solves"]) / float(par["call_seconds"])})
    return out


def write_report(rows: list[dict], out: Path, command: str | None = None) -> None:
    out.mkdir(parents=True, exist_ok=True)
    write_csv(rows, out / "workers.csv", keys=CSV_KEYS)
    L = ["# Two cores: worker processes against one run and two runs side by side", "",
         f"Generated by `{command or 'meetingtime bench workers'}` on "
         f"{datetime.now(UTC):%Y-%m-%d %H:%M UTC}, commit `{commit()}`.",
         f"Machine: {machine()}. Grid k x k vs the RW evader, SQP (daqp), KKT tolerance "
         "1e-8, BLAS threads as `design_pursuer` sets them (one up to n = 100 and in each "
         "worker; the library's default above). The same work in every mode: replicate r's "
         "start of `bench hopping` and H restarts (hop seed (r, 0)), no time limit. "
         "`alone`: one call; `side by side`: two such calls at once in two processes (mean "
         "of the two); `workers=2`: `design_pursuer(..., starts=2, workers=2)`, start 0 the "
         "same work, start 1 beside it. `start-up`: seconds from the call to start 0's "
         "beginning in its worker. Throughput: local solves (hops + 1, every start) per "
         "second of the call's wall time (side by side: both calls' solves over the longer "
         "call); start 1 of `workers=2` is other work, so its call may last longer than "
         "start 0.", "",
         "| grid | H | start 0 alone (s) | side by side (s) | in a worker (s) | worker start-up "
         "(s) | workers=2 call (s) | same minimum | solves/s alone | side by side | "
         "workers=2 |",
         "|---|---:|---:|---:|---:|---:|---:|---|---:|---:|---:|"]
    for s in summarise(rows):
        if not s["complete"]:
            L.append(f"| {s['grid']} | incomplete (a job failed: see the CSV) |")
            continue
        L.append(f"| {s['grid']} | {s['hops']} | {s['alone']:.2f} | {s['pair']:.2f} "
                 f"({s['pair'] / s['alone']:.2f}x) | {s['worker']:.2f} "
                 f"({s['worker'] / s['alone']:.2f}x) | {s['began']:.2f} | {s['call']:.2f} | "
                 f"{'yes' if s['same'] else 'no'} | {s['rate_alone']:.3g} | "
                 f"{s['rate_pair']:.3g} | {s['rate_workers']:.3g} |")
    (out / "workers.md").write_text("\n".join(L) + "\n")


def load_rows(path) -> list[dict]:
    rows = read_start_rows(path, {"call_seconds", "start0_seconds", "start0_began", "solves",
                                  "objective", "wall_seconds"})
    for r in rows:
        r["copy"], r["hops"] = int(r["copy"]), int(r["hops"])
    return rows


def _hops(text: str) -> int:
    """``--hops``: an integer >= 0."""
    if text.isdigit():
        return int(text)
    raise argparse.ArgumentTypeError(f"expected an integer >= 0, not {text!r}")


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--out", type=Path, default=Path("bench/results"))
    p.add_argument("--sides", type=grid_sides, default=(6, 10))
    p.add_argument("--hops", type=_hops, default=25,
                   help="restarts after the first local solve (0: one local solve per start)")
    p.add_argument("--replicate", type=int, default=2, choices=range(10),
                   help="the start of bench hopping's replicate r (0..9)")
    p.add_argument("--from-csv", default=None,
                   help="write the report of a workers.csv without running anything")
    p.add_argument("-q", "--quiet", action="store_true")


def _run(args) -> int:
    return run_sweep(
        args, "workers",
        lambda checkpoint: run_workers(args.sides, args.hops, args.replicate, not args.quiet,
                                       checkpoint=checkpoint),
        lambda rows, cmd: write_report(rows, args.out, command=cmd),
        load_rows)
