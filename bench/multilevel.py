r"""``meetingtime bench multilevel``: coarse-to-fine starts against random starts.

For each even grid side ``k``, the ``k/2 x k/2`` grid (vs its RW evader) is solved first by
restarts with the variable-neighbourhood polish of ``bench/results/hopping_vns.md``
(``design_pursuer(..., hops=10**6, hop_alpha=1, hop_intensify=((0.02, 15, 4), (0.5, 15)),
time_limit=coarse budget)``, as replicate ``c`` of ``bench hopping``: from
``solvers.starting_points(coarse, c + 1, seed=0)[c]`` with hop seed ``c``).  Its best chain
is prolonged to the ``k x k`` grid by :func:`solvers.multilevel.prolong_grid_start` with
noise seeds ``s < N`` (``ε = 0.05``), and SQP (daqp) runs from each prolonged start.  The
``random`` configuration runs SQP from ``problem.random_feasible(s)``, ``s < N``: the same
number of local solves.  Each configuration runs in its own process (untimed 2 x 2 warm-up)
with all its starts.  A hit is a minimum within ``1e-6`` relative of ``F*`` (the best of
any run here or ``--best``).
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
    budgets_by_side,
    commit,
    grid_sides,
    machine,
    read_start_rows,
    run_row,
    run_sweep,
    start_rows,
    start_sweep_arguments,
    write_csv,
)
from .design import tolerance
from .isolate import forkserver_context
from .kinds import warm_up

__all__ = ["run_multilevel", "summarise"]

RTOL = 1e-6
EPSILON = 0.05
COARSE_POLISH = ((0.02, 15, 4), (0.5, 15))
MODES = ("prolonged", "random")
CSV_KEYS = ["grid", "mode", "index", "status", "objective", "kkt", "feasible", "seconds",
            "iterations", "coarse_objective", "coarse_seconds", "wall_seconds", "error"]


def local_limit(k: int) -> float:
    """Wall-clock limit of one local solve on the ``k x k`` grid."""
    return 900.0 if k >= 20 else 120.0


def _job(k: int, mode: str, n_starts: int, coarse_budget: float,
         coarse_start: int = 0) -> dict:
    from meetingtime.solvers import design_pursuer, starting_points
    from meetingtime.solvers.multilevel import prolong_grid_start
    from meetingtime.solvers.problems import build_problem

    warm_up("sqp", qp_solver="daqp")
    prob = build_problem(f"grid:{k}x{k}", "rw")
    coarse_obj = coarse_sec = math.nan
    if mode == "prolonged":
        h = k // 2
        coarse = build_problem(f"grid:{h}x{h}", "rw")
        t = time.perf_counter()
        x0 = starting_points(coarse, coarse_start + 1, seed=0)[coarse_start][1]
        rc = design_pursuer(coarse, method="sqp", qp_solver="daqp", x0=x0, hops=10**6,
                            hop_alpha=1, hop_intensify=COARSE_POLISH,
                            time_limit=coarse_budget, seed=coarse_start, tol=tolerance(h))
        coarse_obj, coarse_sec = rc.objective, time.perf_counter() - t
    out = []
    for s in range(n_starts):
        t = time.perf_counter()
        if mode == "prolonged":
            x0 = prolong_grid_start(prob, rc.P, coarse.pi_p, h, h, epsilon=EPSILON, seed=s)
        else:
            x0 = prob.random_feasible(s)
        res = design_pursuer(prob, method="sqp", qp_solver="daqp", x0=x0, tol=tolerance(k),
                             time_limit=local_limit(k))
        out.append({"index": s, "objective": res.objective, "kkt": res.kkt_residual,
                    "feasible": res.verification.feasible,
                    "seconds": time.perf_counter() - t, "iterations": res.iterations,
                    "coarse_objective": coarse_obj, "coarse_seconds": coarse_sec})
    return {"starts": out}


def run_multilevel(sides=(6, 8, 10), n_starts: int = 8, budgets: dict | None = None,
                   workers: int = 1, progress: bool = True,
                   checkpoint: Path | None = None, coarse_start: int = 0) -> list[dict]:
    """One row per (grid, configuration, start); ``budgets[k]`` is the coarse solve's
    budget in seconds for the ``k x k`` grid (default 30), ``coarse_start`` its replicate."""
    from meetingtime import InvalidOptionError

    for k in sides:
        if k % 2:
            raise InvalidOptionError(f"grid side {k} is odd: no coarse grid of half its side")
    ctx = forkserver_context()
    jobs = [(k, mode) for k in sides for mode in MODES]
    rows: list[dict] = []
    done: list[dict] = []

    def one(job):
        k, mode = job
        coarse = (budgets or {}).get(k, 30.0)
        row = run_row(_job, k, mode, n_starts, coarse, coarse_start,
                      key={"grid": f"{k}x{k}", "mode": mode},
                      time_limit=coarse + n_starts * local_limit(k) + 60, context=ctx,
                      rows=done)
        new = start_rows(row, {"grid": row["grid"], "mode": mode})
        rows.extend(new)
        if checkpoint is not None:
            write_csv(rows, checkpoint, keys=CSV_KEYS)
        if progress:
            objs = sorted(r["objective"] for r in new if r.get("objective") is not None)
            print(f"{row['grid']:6s} {mode:10s} {row['status']:7s} "
                  + " ".join(f"{o:.6f}" for o in objs), flush=True)

    with ThreadPoolExecutor(max_workers=workers) as pool:
        list(pool.map(one, jobs))
    order = {(f"{k}x{k}", m): i for i, (k, m) in enumerate(jobs)}
    return sorted(rows, key=lambda r: (order[(r["grid"], r["mode"])],
                                       r["index"] if r["index"] != "" else -1))


def summarise(rows: list[dict], best: dict[str, float] | None = None) -> list[dict]:
    """Per (grid, configuration): hits to ``F*``, best/median/worst, distinct minima, mean
    seconds per local solve, the coarse solve's objective and time."""
    fstar = dict(best or {})
    for r in rows:
        if r["status"] == "ok" and r.get("feasible"):
            fstar[r["grid"]] = min(fstar.get(r["grid"], math.inf), r["objective"])
    out = []
    for key in dict.fromkeys((r["grid"], r["mode"]) for r in rows):
        rs = [r for r in rows if (r["grid"], r["mode"]) == key]
        ok = [r for r in rs if r["status"] == "ok" and r.get("feasible")]
        objs = sorted(r["objective"] for r in ok)
        F = fstar[key[0]]
        out.append({
            "grid": key[0], "mode": key[1], "runs": len(rs), "failed": len(rs) - len(ok),
            "fstar": F, "hits": sum(o <= F * (1 + RTOL) for o in objs),
            "best": objs[0] if objs else math.nan,
            "median": statistics.median(objs) if objs else math.nan,
            "worst": objs[-1] if objs else math.nan,
            "distinct": len({round(o, 6) for o in objs}),
            "seconds": statistics.fmean(r["seconds"] for r in ok) if ok else math.nan,
            "coarse_objective": ok[0]["coarse_objective"] if ok else math.nan,
            "coarse_seconds": ok[0]["coarse_seconds"] if ok else math.nan,
        })
    return out


def write_report(rows: list[dict], out: Path, n_starts: int, workers: int,
                 command: str | None = None, best: dict | None = None,
                 coarse_start: int = 0) -> None:
    write_csv(rows, out / "multilevel.csv", keys=CSV_KEYS)
    stamp = datetime.now(UTC).strftime("%Y-%m-%d %H:%M UTC")
    L = ["# Coarse-to-fine starts against random starts", "",
         f"Generated by `{command or 'meetingtime bench multilevel'}` on {stamp}, commit "
         f"`{commit()}`.",
         f"Machine: {machine()}; {workers} configuration(s) at a time, each in its own "
         "process. Grid k x k vs the RW evader, pi_p = pi_e, SQP (daqp), KKT tolerance 1e-8 "
         f"(1e-6 from 20 x 20 up), {n_starts} local solves per configuration. `prolonged`: "
         "the k/2 x k/2 grid solved first (restarts polished by ball then whole-chain hops, "
         f"`hop_intensify=((0.02, 15, 4), (0.5, 15))`, replicate {coarse_start} of `bench "
         "hopping` (its start and hop seed), the coarse budget), its best "
         "chain prolonged to the k x k grid (`solvers.multilevel.prolong_grid_start`, "
         f"ε = {EPSILON}, noise seed s) and solved from there; `random`: SQP from "
         "`problem.random_feasible(s)`. A hit is within 1e-6 of F* (the best of any run here "
         "or the --best value); time per start is the local solve's (the coarse solve is "
         "its own column).", "",
         "| grid | F* | configuration | coarse minimum | coarse solve (s) | runs | hits | "
         "best | median | worst | distinct minima | mean time per start (s) |",
         "|---|---:|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|"]
    for s in summarise(rows, best):
        coarse = (f"{s['coarse_objective']:.6f} | {s['coarse_seconds']:.1f}"
                  if s["mode"] == "prolonged" and not math.isnan(s["coarse_objective"])
                  else " | ")
        L.append(f"| {s['grid']} | {s['fstar']:.6f} | {s['mode']} | {coarse} | {s['runs']}"
                 f"{' (' + str(s['failed']) + ' failed)' if s['failed'] else ''} | "
                 f"{s['hits']} | {s['best']:.6f} | {s['median']:.6f} | {s['worst']:.6f} | "
                 f"{s['distinct']} | {s['seconds']:.2f} |")
    (out / "multilevel.md").write_text("\n".join(L) + "\n")


def load_rows(path) -> list[dict]:
    return read_start_rows(path, {"objective", "kkt", "seconds", "coarse_objective",
                                  "coarse_seconds", "wall_seconds"})


def _even_sides(text: str) -> tuple[int, ...]:
    sides = grid_sides(text)
    if any(k % 2 for k in sides):
        raise argparse.ArgumentTypeError(f"grid sides must be even (a coarse grid of half "
                                         f"the side), not {text!r}")
    return sides


def add_arguments(p: argparse.ArgumentParser) -> None:
    start_sweep_arguments(p, "multilevel", starts=8, sides=(6, 8, 10), sides_type=_even_sides)
    p.add_argument("--budget", type=budgets_by_side, default={},
                   help="coarse solve's seconds by fine grid side, e.g. '20=240' (default 30)")
    p.add_argument("--coarse-start", type=int, default=0,
                   help="replicate of the coarse solve (start and hop seed as bench hopping)")


def _run(args) -> int:
    return run_sweep(
        args, "multilevel",
        lambda checkpoint: run_multilevel(args.sides, args.starts, args.budget, args.workers,
                                          not args.quiet, checkpoint=checkpoint,
                                          coarse_start=args.coarse_start),
        lambda rows, cmd: write_report(rows, args.out, args.starts, args.workers,
                                       command=cmd, best=args.best,
                                       coarse_start=args.coarse_start),
        load_rows)
