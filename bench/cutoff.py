r"""``meetingtime bench cutoff``: how much of a local SQP solve is its end game.

SQP (daqp) runs to convergence from ``problem.random_feasible(s)``, ``s < N``, on each
grid (vs the RW evader), recording after every iteration the wall time ``t``, the
objective ``f`` (SQP's only decreases) and the KKT residual ``r`` of the iterate.  For a
start ending at the minimum ``F`` after ``T`` seconds, and a residual level ``κ``:

- the *end-game share*: ``1 - t_κ / T``, ``t_κ`` the time of the first iterate with
  ``r <= κ``;
- the *worst gap*: ``max (f - F) / F`` over the iterates with ``r <= κ``.

The cutoff rule of basin hopping (``hop_cutoff=(δ, κ)``, :func:`solvers.sqp.solve`'s
``cutoff``) stops a solve at its first iterate with ``r <= κ`` and ``f > F_inc (1 + δ)``.
It never cuts a solve that would end at or below the incumbent ``F_inc`` when the worst
gap is below ``δ``; the report counts the starts whose worst gap is not (``unsafe``).  The
time it saves depends on the incumbent: the report gives it for ``F_inc`` the lowest
minimum of the sample (the late phase of a run, when restarts seldom beat the incumbent)
as the share of all the starts' time after their cut.
"""

from __future__ import annotations

import argparse
import statistics
import time
from concurrent.futures import ThreadPoolExecutor
from datetime import UTC, datetime
from pathlib import Path

from ._report import (
    commit,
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

__all__ = ["cut_point", "run_cutoff", "summarise", "trajectory"]

KAPPAS = (1e-2, 3e-3, 1e-3)
DELTAS = (0.005, 0.01, 0.02)
NEAR = 0.01  # "near-best" starts: ending within 1 % of F_inc
CSV_KEYS = ["grid", "part", "index", "status", "objective", "kkt", "feasible", "seconds",
            "iterations", "trajectory", "wall_seconds", "error"]


def local_limit(k: int) -> float:
    """Wall-clock limit of one local solve on the ``k x k`` grid."""
    return 900.0 if k >= 20 else 120.0


def _recorded_solve(prob, x0, k: int):
    """SQP (daqp) from ``x0`` with every iterate's ``(t, f)`` recorded: ``(result,
    records, seconds)``."""
    from threadpoolctl import threadpool_limits

    from solvers import sqp

    rec: list[tuple[float, float]] = []
    t0 = time.perf_counter()
    with threadpool_limits(limits=1 if prob.n <= 100 else None, user_api="blas"):
        res = sqp.solve(prob, x0, qp_solver="daqp", tol=tolerance(k),
                        time_limit=local_limit(k),
                        callback=lambda x, f: rec.append((time.perf_counter() - t0, f)))
    return res, rec, time.perf_counter() - t0


def _job(k: int, part: int, parts: int, n_starts: int) -> dict:
    from solvers.cli import build_problem

    warm_up("sqp", qp_solver="daqp")
    prob = build_problem(f"grid:{k}x{k}", "rw")
    out = []
    for s in range(part, n_starts, parts):
        res, rec, seconds = _recorded_solve(prob, prob.random_feasible(s), k)
        # the residual of the iterate after step j is computed at the start of step j + 1
        # (the records with "accepted", one per callback); the last iterate's is the result's
        kkts = [*[h["kkt"] for h in res.history if "accepted" in h][1:], res.kkt_residual]
        traj = ";".join(f"{t:.4f}:{f:.12g}:{r:.3e}"
                        for (t, f), r in zip(rec, kkts, strict=True))
        out.append({"index": s, "objective": res.objective, "kkt": res.kkt_residual,
                    "feasible": res.verification.feasible and res.success,
                    "seconds": seconds, "iterations": res.iterations, "trajectory": traj})
    return {"starts": out}


def trajectory(row: dict) -> list[tuple[float, float, float]]:
    """``(t, f, r)`` of every iterate of a row."""
    text = row.get("trajectory") or ""
    return [tuple(float(v) for v in p.split(":")) for p in text.split(";") if p]


def cut_point(row: dict, f_inc: float, delta: float, kappa: float) -> float | None:
    """Seconds at which the cutoff rule ``(δ, κ)`` with incumbent ``f_inc`` would stop the
    row's solve (the first iterate with ``r <= κ`` and ``f > f_inc (1 + δ)``), or None."""
    return next((t for t, f, r in trajectory(row) if r <= kappa and f > f_inc * (1 + delta)),
                None)


def _stats(row: dict, kappa: float) -> tuple[float, float]:
    """``(end-game share, worst gap)`` of a row at residual level ``κ`` (module docstring)."""
    traj, F, T = trajectory(row), row["objective"], row["seconds"]
    below = [(t, f) for t, f, r in traj if r <= kappa]
    if not below:
        return 0.0, 0.0
    return 1 - below[0][0] / T, max((f - F) / F for _, f in below)


def summarise(rows: list[dict], best: dict[str, float] | None = None) -> list[dict]:
    """Per (grid, κ): starts, median end-game share, median and worst gap, and per ``δ``
    the unsafe starts and the share of time saved with ``F_inc`` the sample's lowest
    minimum (or ``best[grid]``, if lower)."""
    out = []
    for grid in dict.fromkeys(r["grid"] for r in rows):
        ok = [r for r in rows if r["grid"] == grid and r["status"] == "ok" and r["feasible"]]
        if not ok:
            continue
        f_inc = min([r["objective"] for r in ok] + [(best or {}).get(grid, float("inf"))])
        total = sum(r["seconds"] for r in ok)
        for kappa in KAPPAS:
            st = [_stats(r, kappa) for r in ok]
            s = {"grid": grid, "kappa": kappa, "starts": len(ok),
                 "failed": sum(r["grid"] == grid for r in rows) - len(ok), "f_inc": f_inc,
                 "mean_seconds": total / len(ok),
                 "share": statistics.median(a for a, _ in st),
                 "gap_median": statistics.median(g for _, g in st),
                 "gap_worst": max(g for _, g in st),
                 # the starts that matter most: those ending near the incumbent
                 "gap_near": max((g for (_, g), r in zip(st, ok, strict=True)
                                  if r["objective"] <= f_inc * (1 + NEAR)),
                                 default=float("nan"))}
            for delta in DELTAS:
                cuts = [(r, cut_point(r, f_inc, delta, kappa)) for r in ok]
                s[f"unsafe_{delta:g}"] = sum(g >= delta for _, g in st)
                s[f"saved_{delta:g}"] = sum(r["seconds"] - c for r, c in cuts
                                            if c is not None) / total
            out.append(s)
    return out


def run_cutoff(sides=(6, 8, 10), n_starts: int = 40, workers: int = 1,
               progress: bool = True, checkpoint: Path | None = None) -> list[dict]:
    """One row per (grid, start); each grid's starts split over ``workers`` jobs."""
    ctx = forkserver_context()
    jobs = [(k, p) for k in sides for p in range(workers)]
    rows: list[dict] = []
    done: list[dict] = []

    def one(job):
        k, part = job
        n_here = len(range(part, n_starts, workers))
        row = run_row(_job, k, part, workers, n_starts,
                      key={"grid": f"{k}x{k}", "part": part},
                      time_limit=n_here * (local_limit(k) + 10) + 60, context=ctx, rows=done)
        new = start_rows(row, {"grid": row["grid"], "part": part})
        rows.extend(new)
        if checkpoint is not None:
            write_csv(rows, checkpoint, keys=CSV_KEYS)
        if progress:
            print(f"{row['grid']:6s} part {part} {row['status']:7s} {len(new)} starts",
                  flush=True)

    with ThreadPoolExecutor(max_workers=workers) as pool:
        list(pool.map(one, jobs))
    return sorted(rows, key=lambda r: (int(r["grid"].split("x")[0]),
                                       r["index"] if r["index"] != "" else -1))


def write_report(rows: list[dict], out: Path, n_starts: int, workers: int,
                 command: str | None = None, best: dict | None = None) -> None:
    write_csv(rows, out / "cutoff.csv", keys=CSV_KEYS)
    stamp = datetime.now(UTC).strftime("%Y-%m-%d %H:%M UTC")
    heads = " | ".join(f"unsafe δ={d:g} | saved δ={d:g}" for d in DELTAS)
    L = ["# The end game of a local SQP solve, and the cutoff rule", "",
         f"Generated by `{command or 'meetingtime bench cutoff'}` on {stamp}, commit "
         f"`{commit()}`.",
         f"Machine: {machine()}; {workers} job(s) at a time, each in its own process. Grid "
         "k x k vs the RW evader, pi_p = pi_e, SQP (daqp) to KKT tolerance 1e-8 (1e-6 from "
         f"20 x 20 up) from `problem.random_feasible(s)`, s < {n_starts}. At residual level "
         "κ: `end game` = median share of a solve's time after its first iterate with KKT "
         "residual <= κ; `gap` = (f - F) / F over the iterates with residual <= κ (F the "
         "minimum the solve reached): median over starts of each start's worst, the worst of "
         f"all, and the worst of the starts that end within {100 * NEAR:g} % of F_inc. "
         "The cutoff rule (δ, κ) (`hop_cutoff`) stops a solve at its first "
         "iterate with residual <= κ and f > F_inc (1 + δ): `unsafe` = starts whose worst "
         "gap is >= δ (a solve like it could be cut although it would end at the "
         "incumbent), `saved` = share of all the starts' time after their cut, for F_inc = "
         "the lowest minimum of the sample" + (" or the --best value" if best else "") + ".", "",
         f"| grid | F_inc | starts | mean time per start (s) | κ | end game | median gap | "
         f"worst gap | worst gap near F_inc | {heads} |",
         "|---|---:|---:|---:|---:|---:|---:|---:|---:|" + "---:|" * (2 * len(DELTAS))]
    for s in summarise(rows, best):
        cells = " | ".join(f"{s[f'unsafe_{d:g}']} | {100 * s[f'saved_{d:g}']:.0f} %"
                           for d in DELTAS)
        L.append(f"| {s['grid']} | {s['f_inc']:.6f} | {s['starts']}"
                 f"{' (' + str(s['failed']) + ' failed)' if s['failed'] else ''} | "
                 f"{s['mean_seconds']:.2f} | {s['kappa']:g} | {100 * s['share']:.0f} % | "
                 f"{s['gap_median']:.1e} | {s['gap_worst']:.1e} | {s['gap_near']:.1e} | "
                 f"{cells} |")
    (out / "cutoff.md").write_text("\n".join(L) + "\n")


def load_rows(path) -> list[dict]:
    return read_start_rows(path, {"objective", "kkt", "seconds", "wall_seconds"})


def add_arguments(p: argparse.ArgumentParser) -> None:
    start_sweep_arguments(p, "cutoff", starts=40, sides=(6, 8, 10))


def _run(args) -> int:
    return run_sweep(
        args, "cutoff",
        lambda checkpoint: run_cutoff(args.sides, args.starts, args.workers, not args.quiet,
                                      checkpoint=checkpoint),
        lambda rows, cmd: write_report(rows, args.out, args.starts, args.workers,
                                       command=cmd, best=args.best),
        load_rows)
