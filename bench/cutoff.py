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

With ``--from-chain CHAIN`` the starts are ball hops from that chain instead (the moves of
:class:`solvers.hopping.BallPerturbation`, ``--hop-radius``, ``--hop-alpha``,
``--hop-inner``, the draws of ``default_rng(s)``), solved by ``--method`` with
``--qp-solver`` on one BLAS thread (as in a worker of the hopping): the end game of the
solves of basin hopping near a deep minimum, where the improvements left are small, at the
finer residual levels ``KAPPAS_HOPS`` and margins ``DELTAS_HOPS`` (F_inc the chain's
objective, or ``--best`` if lower).  A solve that ends below F_inc by ``ε`` is cut by
``(δ, κ)`` when its gap at ``κ`` exceeds about ``δ + ε``: the gaps say which tiers of a
cutoff (``hop_cutoff=((δ_1, κ_1), ...)``) keep such solves.  ``--save-lower`` keeps the
end chains of the hops that end lower than F_inc (new best minima:
``chains/{k}x{k}_hop{s}.csv`` in ``--out``, named in the row's ``chain``), so that a new
best known can be checked (``meetingtime evaluate``) and reused.

``--hop-centres 'r,c;r,c'`` (with ``--from-chain``) centres hop ``s`` on the ``s``-th of these
grid nodes (row ``r``, column ``c``, in turn) instead of a random node: the hops aimed at a
region, e.g. the patch where a deeper minimum differs.  ``--fields CHAIN ...`` compares
every hop's end with these chains by their direction fields
(:func:`solvers.relink.direction_field`, each node's most likely successor): the row's
``fields`` counts, per chain, the nodes whose successor differs (0: the hop ended in that
chain's lanes, its funnel), and the report counts the hops that end in each.

``--rules`` (with ``--from-chain``) names whole hop cutoffs, in a hopping plan's text
(tiers ``1e-4/1e-3;1e-5/1e-5``, trend tiers ``0/inf/5``): each is replayed on the recorded
iterates of every solve by the solver's own stopping test (:func:`replay`,
:func:`solvers.sqp.cutoff_stops`), with F_inc the chain's objective.  The report's last
table gives, per rule, the solves it cuts, the improvements (ends below F_inc by more
than :data:`IMPROVED`) it keeps, the ends of those it loses and the time it saves: the
same hops judged by every rule, which a run of the hopping (whose hops depend on its
earlier cuts) cannot give.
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

__all__ = ["chain_fields", "cut_point", "field_counts", "field_names", "field_text", "hop_centre",
           "run_cutoff", "summarise", "trajectory"]

KAPPAS = (1e-2, 3e-3, 1e-3)
DELTAS = (0.005, 0.01, 0.02)
KAPPAS_HOPS = (1e-2, 1e-3, 1e-4, 1e-5)  # (the levels and margins with --from-chain)
DELTAS_HOPS = (1e-5, 1e-4, 1e-3)
NEAR = 0.01  # "near-best" starts: ending within 1 % of F_inc
RULES = ((1e-4, 1e-3), (1e-5, 1e-5)), (0.0, math.inf, 5.0)  # --rules (with --from-chain)
IMPROVED = 1e-6  # an improvement ends below F_inc by more than this (relative)
CSV_KEYS = ["grid", "part", "index", "status", "objective", "kkt", "feasible", "seconds",
            "iterations", "trajectory", "chain", "centre", "fields", "wall_seconds", "error"]


def local_limit(k: int) -> float:
    """Wall-clock limit of one local solve on the ``k x k`` grid."""
    return 900.0 if k >= 20 else 120.0


def _recorded_solve(prob, x0, k: int, method: str = "sqp", qp_solver: str = "daqp",
                    threads: int | None = None):
    """``method`` (``sqp`` or ``sqp-lbfgs``) with ``qp_solver`` from ``x0``, every
    iterate's ``(t, f)`` recorded: ``(result, records, seconds)``.  BLAS threads:
    ``threads``, or one up to n = 100 and the default above."""
    from meetingtime.solvers import sqp
    from meetingtime.solvers.api import METHODS
    from threadpoolctl import threadpool_limits

    rec: list[tuple[float, float]] = []
    mod, opts = METHODS[method]
    if mod is not sqp:
        raise ValueError(f"bench cutoff records the SQP methods only, not {method!r}")
    t0 = time.perf_counter()
    limit = threads if threads is not None else 1 if prob.n <= 100 else None
    with threadpool_limits(limits=limit, user_api="blas"):
        res = sqp.solve(prob, x0, qp_solver=qp_solver, tol=tolerance(k),
                        time_limit=local_limit(k), **opts,
                        callback=lambda x, f: rec.append((time.perf_counter() - t0, f)))
    return res, rec, time.perf_counter() - t0


def hop_centre(centres, s: int) -> int:
    """The node hop ``s`` is centred on with ``--hop-centres``: the ``s``-th in turn."""
    return centres[s % len(centres)]


def _starts(prob, n_starts: int, hops: dict | None):
    """Start ``s`` for ``s < n_starts``: ``problem.random_feasible(s)``, or with ``hops``
    the ball hop from its chain with the draws of ``default_rng(s)`` (centred on the
    ``s``-th of ``hops["centres"]`` in turn, if any)."""
    if hops is None:
        return prob.random_feasible
    import numpy as np
    from meetingtime.solvers.hopping import BallPerturbation

    from meetingtime.io import read_array

    x = prob.from_matrix(read_array(hops["chain"]))

    centres = hops.get("centres") or ()

    def start(s: int):
        move = BallPerturbation(prob, hops["alpha"], hops["radius"], np.random.default_rng(s),
                                focus=1.0 if centres else 0.0, inner=hops.get("inner", 1.0))
        if centres:  # (focused centres with a one-node patch: always that node)
            move.patch = np.array([hop_centre(centres, s)])
        return move(x)

    return start


def _job(k: int, part: int, parts: int, n_starts: int, hops: dict | None = None) -> dict:
    from meetingtime.solvers.problems import build_problem

    method, qp = (hops["method"], hops["qp_solver"]) if hops else ("sqp", "daqp")
    warm_up(method, qp_solver=qp)
    prob = build_problem(f"grid:{k}x{k}", "rw")
    start = _starts(prob, n_starts, hops)
    fields = chain_fields(hops)
    centres = (hops or {}).get("centres") or ()
    out = []
    for s in range(part, n_starts, parts):
        res, rec, seconds = _recorded_solve(prob, start(s), k, method, qp,
                                            threads=1 if hops else None)
        # the residual of the iterate after step j is computed at the start of step j + 1
        # (the records with "accepted", one per callback); the last iterate's is the result's
        kkts = [*[h["kkt"] for h in res.history if "accepted" in h][1:], res.kkt_residual]
        traj = ";".join(f"{t:.4f}:{f:.12g}:{r:.3e}"
                        for (t, f), r in zip(rec, kkts, strict=True))
        ok = bool(res.verification.feasible and res.success)
        out.append({"index": s, "objective": res.objective, "kkt": res.kkt_residual,
                    "feasible": ok, "seconds": seconds, "iterations": res.iterations,
                    "trajectory": traj, "chain": _save_lower(hops, k, s, res, ok),
                    "centre": _node_text(hop_centre(centres, s), k) if centres else "",
                    "fields": field_text(res.P, fields)})
    return {"starts": out}


def field_names(paths) -> list[str]:
    """Labels of the ``--fields`` chains: each file's name, with as many of its folders in
    front as make the labels distinct (two runs' ``chains/20x20_..._0.csv``)."""
    parts = [Path(p).parts for p in paths]
    for k in range(1, max((len(q) for q in parts), default=1) + 1):
        names = ["/".join(q[-k:]) for q in parts]
        if len(set(names)) == len(names):
            return names
    return [str(p) for p in paths]  # (the same path twice)


def chain_fields(hops: dict | None) -> list[tuple[str, object]]:
    """``(label, direction field)`` of each chain of ``hops["fields"]`` (``--fields``)."""
    from meetingtime.solvers.relink import direction_field

    from meetingtime.io import read_array

    paths = (hops or {}).get("fields") or ()
    return [(name, direction_field(read_array(f)))
            for name, f in zip(field_names(paths), paths, strict=True)]


def field_text(P, fields) -> str:
    """``name:d;name:d``: per compared chain, the nodes where ``P``'s most likely successor
    differs from its (``""`` without ``--fields``)."""
    from meetingtime.solvers.relink import direction_field

    d = direction_field(P)
    return ";".join(f"{name}:{int((d != f).sum())}" for name, f in fields)


def field_counts(row: dict) -> dict[str, int]:
    """The row's ``fields`` back as ``{name: nodes whose successor differs}``."""
    text = row.get("fields") or ""
    return {n: int(v) for n, v in (p.rsplit(":", 1) for p in text.split(";"))} if text \
        else {}


def _node_text(node: int, k: int) -> str:
    return f"{node // k},{node % k}"


def _save_lower(hops: dict | None, k: int, s: int, res, ok: bool) -> str:
    """With ``hops["save"]`` (a folder, ``--save-lower``): write the verified end chain of
    hop ``s`` if it is lower than the chain it hopped from (by more than
    ``IMPROVE_RTOL``, relative) and return its file name; else ``""``."""
    from meetingtime.solvers.hopping import IMPROVE_RTOL

    from meetingtime.io import save_chain

    if not (hops and hops.get("save") and ok):
        return ""
    f_inc = hops["objective"]
    if res.objective >= f_inc - IMPROVE_RTOL * abs(f_inc):
        return ""
    path = Path(hops["save"]) / f"{k}x{k}_hop{s}.csv"
    path.parent.mkdir(parents=True, exist_ok=True)
    save_chain(path, res.P)
    return path.name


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


def summarise(rows: list[dict], best: dict[str, float] | None = None,
              kappas=KAPPAS, deltas=DELTAS, f_inc: dict[str, float] | None = None
              ) -> list[dict]:
    """Per (grid, κ in ``kappas``): starts, median end-game share, median and worst gap,
    and per ``δ`` in ``deltas`` the unsafe starts and the share of time saved with
    ``F_inc`` the sample's lowest minimum (or ``best[grid]`` or ``f_inc[grid]``, if
    lower)."""
    out = []
    for grid in dict.fromkeys(r["grid"] for r in rows):
        ok = [r for r in rows if r["grid"] == grid and r["status"] == "ok" and r["feasible"]]
        if not ok:
            continue
        f_inc_ = min([r["objective"] for r in ok] + [(best or {}).get(grid, float("inf")),
                                                    (f_inc or {}).get(grid, float("inf"))])
        total = sum(r["seconds"] for r in ok)
        for kappa in kappas:
            st = [_stats(r, kappa) for r in ok]
            s = {"grid": grid, "kappa": kappa, "starts": len(ok),
                 "failed": sum(r["grid"] == grid for r in rows) - len(ok), "f_inc": f_inc_,
                 "mean_seconds": total / len(ok),
                 "share": statistics.median(a for a, _ in st),
                 "gap_median": statistics.median(g for _, g in st),
                 "gap_worst": max(g for _, g in st),
                 # the starts that matter most: those ending near the incumbent
                 "gap_near": max((g for (_, g), r in zip(st, ok, strict=True)
                                  if r["objective"] <= f_inc_ * (1 + NEAR)),
                                 default=float("nan"))}
            for delta in deltas:
                cuts = [(r, cut_point(r, f_inc_, delta, kappa)) for r in ok]
                s[f"unsafe_{delta:g}"] = sum(g >= delta for _, g in st)
                s[f"saved_{delta:g}"] = sum(r["seconds"] - c for r, c in cuts
                                            if c is not None) / total
            out.append(s)
    return out


def run_cutoff(sides=(6, 8, 10), n_starts: int = 40, workers: int = 1,
               progress: bool = True, checkpoint: Path | None = None,
               hops: dict | None = None) -> list[dict]:
    """One row per (grid, start); each grid's starts split over ``workers`` jobs
    (``hops``: ball hops from a chain, :func:`_starts`)."""
    ctx = forkserver_context()
    jobs = [(k, p) for k in sides for p in range(workers)]
    rows: list[dict] = []
    done: list[dict] = []

    def one(job):
        k, part = job
        n_here = len(range(part, n_starts, workers))
        row = run_row(_job, k, part, workers, n_starts, hops,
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


def _header(n_starts: int, hops: dict | None) -> str:
    from meetingtime.solvers.hopping import format_radius

    if hops is None:
        return ("SQP (daqp) to KKT tolerance 1e-8 (1e-6 from 20 x 20 up) from "
                f"`problem.random_feasible(s)`, s < {n_starts}")
    radius = format_radius(hops["radius"])
    aimed = ""
    if hops.get("centres"):
        k = math.isqrt(hops["n"])
        aimed = (f", hop s centred on the s-th of the nodes (row, col) "
                 f"{'; '.join(_node_text(c, k) for c in hops['centres'])} in turn")
    inner = hops.get("inner", 1.0)
    inner = "" if inner == 1.0 else f", the flows within the ball redrawn with weight β = {inner:g}"
    return (f"{hops['method']} ({hops['qp_solver']}) to KKT tolerance 1e-8 (1e-6 from 20 x 20 "
            f"up), one BLAS thread, from the ball hops (radius {radius}, α = "
            f"{hops['alpha']:g}{inner}) of `{hops['chain']}` with the draws of `default_rng(s)`"
            f"{aimed}, s < {n_starts} (F_inc: the chain's objective, "
            f"{hops['objective']:.10f}, or the lowest minimum below it)")


def write_report(rows: list[dict], out: Path, n_starts: int, workers: int,
                 command: str | None = None, best: dict | None = None,
                 hops: dict | None = None) -> None:
    write_csv(rows, out / "cutoff.csv", keys=CSV_KEYS)
    kappas, deltas = (KAPPAS_HOPS, DELTAS_HOPS) if hops else (KAPPAS, DELTAS)
    f_inc = {r["grid"]: hops["objective"] for r in rows} if hops else None
    stamp = datetime.now(UTC).strftime("%Y-%m-%d %H:%M UTC")
    heads = " | ".join(f"unsafe δ={d:g} | saved δ={d:g}" for d in deltas)
    L = ["# The end game of a local SQP solve, and the cutoff rule", "",
         f"Generated by `{command or 'meetingtime bench cutoff'}` on {stamp}, commit "
         f"`{commit()}`.",
         f"Machine: {machine()}; {workers} job(s) at a time, each in its own process. Grid "
         f"k x k vs the RW evader, pi_p = pi_e, {_header(n_starts, hops)}. At residual level "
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
         "|---|---:|---:|---:|---:|---:|---:|---:|---:|" + "---:|" * (2 * len(deltas))]
    for s in summarise(rows, best, kappas, deltas, f_inc):
        cells = " | ".join(f"{s[f'unsafe_{d:g}']} | {100 * s[f'saved_{d:g}']:.0f} %"
                           for d in deltas)
        L.append(f"| {s['grid']} | {s['f_inc']:.6f} | {s['starts']}"
                 f"{' (' + str(s['failed']) + ' failed)' if s['failed'] else ''} | "
                 f"{s['mean_seconds']:.2f} | {s['kappa']:g} | {100 * s['share']:.0f} % | "
                 f"{s['gap_median']:.1e} | {s['gap_worst']:.1e} | {s['gap_near']:.1e} | "
                 f"{cells} |")
    if hops and hops.get("rules"):
        L += _rules_table(rows, hops)
    if hops and hops.get("fields"):
        L += _fields_table(rows, hops)
    lower = [r for r in rows if r.get("chain")]
    if lower:
        L += ["", "Hops that end lower than the chain they hop from (their end chains, "
              "`--save-lower`):", "", "| grid | hop | objective | KKT | chain |",
              "|---|---:|---:|---:|---|"]
        L += [f"| {r['grid']} | {r['index']} | {r['objective']:.10f} | {r['kkt']:.1e} | "
              f"`chains/{r['chain']}` |" for r in lower]
    (out / "cutoff.md").write_text("\n".join(L) + "\n")


def _fields_table(rows: list[dict], hops: dict) -> list[str]:
    """Per ``--fields`` chain: the hops that end in its direction field, and the fewest
    nodes where an end's differs (``hops`` with ``centres``: per centre as well)."""
    ok = [r for r in rows if r["status"] == "ok" and r["feasible"]]
    names = field_names(hops["fields"])
    missing = sorted({n for r in ok for n in names if n not in field_counts(r)})
    if missing:  # (--from-csv with other --fields than the run's)
        from meetingtime import InvalidOptionError
        raise InvalidOptionError(f"--fields: the rows do not compare their ends with "
                                 f"{', '.join(missing)} (give the run's --fields)")
    groups = [("all", ok)]
    if hops.get("centres"):
        groups += [(f"centre {c}", [r for r in ok if r.get("centre") == c])
                   for c in dict.fromkeys(r.get("centre") for r in ok)]
    L = ["", "The hops' ends against the chains of `--fields` by direction field "
         "(`solvers.relink.direction_field`, each node's most likely successor): `in` = "
         "hops that end with the chain's field (no node differs), `fewest` = the fewest "
         "nodes whose successor differs, `ends` = objective range of the hops.", "",
         "| hops | " + " | ".join(f"in `{n}` | fewest" for n in names) + " | ends |",
         "|---|" + "---:|---:|" * len(names) + "---|"]
    for label, group in groups:
        if not group:
            continue
        counts = [field_counts(r) for r in group]
        cells = " | ".join(f"{sum(c[n] == 0 for c in counts)} of {len(group)} | "
                           f"{min(c[n] for c in counts)}" for n in names)
        f = [r["objective"] for r in group]
        L.append(f"| {label} | {cells} | {min(f):.6f} – {max(f):.6f} |")
    return L


def _rules_table(rows: list[dict], hops: dict) -> list[str]:
    from meetingtime.solvers.cutoff import format_cutoff

    L = []
    for grid in dict.fromkeys(r["grid"] for r in rows):
        ok = [r for r in rows if r["grid"] == grid and r["status"] == "ok" and r["feasible"]]
        if not ok:
            continue
        f_inc = hops["objective"]
        L += ["", f"Hop cutoffs replayed on these {len(ok)} solves ({grid}, F_inc = the "
              f"chain's {f_inc:.10f}; `solvers.sqp.cutoff_stops` on the recorded iterates, "
              "`bench.cutoff.replay`): an *improvement* ends below F_inc by more than "
              f"{IMPROVED:g} (relative); `lost` lists the ends of the improvements a rule "
              "cuts (relative to F_inc), `saved` the share of all the solves' time after "
              "their cut.", "",
              "| hop cutoff | solves cut | improvements kept | lost | saved |",
              "|---|---:|---:|---|---:|"]
        for s in replay_rules(ok, f_inc, hops["rules"]):
            lost = ", ".join(f"{(f - f_inc) / f_inc:.1e}" for f in s["lost"]) or "none"
            L.append(f"| `{format_cutoff(s['rule'], '/')}` | {s['cut']} | "
                     f"{s['kept']} of {s['improvements']} | {lost} | "
                     f"{100 * s['saved']:.0f} % |")
    return L


def load_rows(path) -> list[dict]:
    return read_start_rows(path, {"objective", "kkt", "seconds", "wall_seconds"})


def add_arguments(p: argparse.ArgumentParser) -> None:
    start_sweep_arguments(p, "cutoff", starts=40, sides=(6, 8, 10))
    p.add_argument("--from-chain", type=Path, default=None,
                   help="starts: ball hops from this chain (P_p of a k x k grid, .csv or .npy) "
                        "instead of random chains; the grid is the chain's")
    p.add_argument("--hop-radius", type=_radius_arg, default=4,
                   help="with --from-chain: a radius, or mixed radii '4|2' (each hop draws one)")
    p.add_argument("--rules", type=_rules_arg, default=RULES,
                   help="with --from-chain: hop cutoffs to replay on the recorded solves, "
                        "space-separated, each as in a bench hopping plan (tiers 'd/k;d/k', "
                        "trend tiers 'd/k/c', e.g. '1e-4/1e-3;1e-5/1e-5 0/inf/5')")
    p.add_argument("--hop-alpha", type=float, default=0.02, help="with --from-chain")
    p.add_argument("--hop-inner", type=float, default=1.0,
                   help="with --from-chain: the weight 0 < beta <= 1 of the random flows "
                        "within the ball (1: redrawn; less: a partial redraw)")
    p.add_argument("--method", choices=("sqp", "sqp-lbfgs"), default="sqp-lbfgs",
                   help="with --from-chain (random starts: sqp)")
    p.add_argument("--qp-solver", default="piqp", help="with --from-chain (random starts: "
                                                       "daqp)")
    p.add_argument("--hop-centres", type=_centres_arg, default=None,
                   help="with --from-chain: hop s is centred on the s-th of these grid nodes "
                        "'row,col;row,col' in turn (default: a random node)")
    p.add_argument("--fields", type=Path, nargs="+", default=None,
                   help="with --from-chain: chains to compare each hop's end with by their "
                        "direction fields (the nodes whose most likely successor differs)")
    p.add_argument("--save-lower", action="store_true",
                   help="with --from-chain: write the end chains of the hops that end lower "
                        "than the chain (chains/ in --out)")


def _radius_arg(text: str):
    """``--hop-radius``: ``4`` or mixed radii ``4|2`` (:func:`solvers.hopping.check_radius`)."""
    from meetingtime.solvers.hopping import check_radius

    try:
        return check_radius([int(v) for v in text.split("|")])  # (one: that radius)
    except ValueError as exc:
        raise argparse.ArgumentTypeError(f"a radius >= 0 or radii '4|2', not "
                                         f"{text!r} ({exc})") from None


def _centres_arg(text: str) -> tuple[tuple[int, int], ...]:
    """``--hop-centres``: grid nodes ``row,col`` separated by ``;``."""
    try:
        nodes = tuple(tuple(int(v) for v in t.split(",")) for t in text.split(";"))
    except ValueError:
        nodes = ()
    if not nodes or any(len(n) != 2 or min(n) < 0 for n in nodes):
        raise argparse.ArgumentTypeError(f"grid nodes 'row,col;row,col' (from 0), not "
                                         f"{text!r}")
    return nodes


def _rules_arg(text: str) -> tuple:
    """``--rules``: hop cutoffs in the plan's form, separated by spaces."""
    from meetingtime.solvers.cutoff import parse_cutoff

    try:
        rules = tuple(parse_cutoff(t, "/") for t in text.split())
    except ValueError as exc:
        raise argparse.ArgumentTypeError(str(exc)) from None
    if not rules or any(isinstance(r[-1], str) for r in rules):
        raise argparse.ArgumentTypeError("give hop cutoffs such as '0/1e-3' or "
                                         "'1e-4/1e-3;0/inf/5' (no 'polish' scope)")
    return rules


def replay(row: dict, f_inc: float, rule) -> float | None:
    """Seconds at which the hop cutoff ``rule`` (:func:`solvers.hopping.check_cutoff`)
    with incumbent ``f_inc`` would have stopped the row's solve, or None: the SQP's own
    test (:func:`solvers.sqp.cutoff_stops`) applied to the recorded iterates as the solve
    met them — at the start of step ``j`` the objective and residual of the iterate
    after step ``j - 1`` (the start's are not recorded: its residual is far above any
    ``κ`` of a hop, and no trend tier acts before the fifth step)."""
    from meetingtime.solvers.cutoff import cutoff_thresholds, cutoff_tiers
    from meetingtime.solvers.sqp import check_cutoff as sqp_tiers
    from meetingtime.solvers.sqp import cutoff_stops

    tiers = sqp_tiers(cutoff_thresholds(cutoff_tiers(rule)[0], f_inc))
    traj = trajectory(row)
    trail = [math.nan]  # (the start's objective: never inside a trend tier's window)
    for t, f, r in traj[:-1]:  # (the last iterate ends the solve: nothing left to cut)
        trail.append(f)
        if cutoff_stops(tiers, f, r, trail):
            return t
    return None


def replay_rules(rows: list[dict], f_inc: float, rules, improve: float = IMPROVED
                 ) -> list[dict]:
    """Per hop cutoff in ``rules``: the solves it cuts, the *improvements* (solves ending
    below ``f_inc`` by more than ``improve``, relative) it keeps and the ends of those it
    cuts, and the share of the solves' time it saves."""
    total = sum(r["seconds"] for r in rows)
    better = [r for r in rows if r["objective"] < f_inc * (1 - improve)]
    out = []
    for rule in rules:
        cuts = [(r, replay(r, f_inc, rule)) for r in rows]
        lost = [r["objective"] for r, c in cuts if c is not None and r in better]
        out.append({"rule": rule, "cut": sum(c is not None for _, c in cuts),
                    "improvements": len(better), "kept": len(better) - len(lost),
                    "lost": sorted(lost),
                    "saved": sum(r["seconds"] - c for r, c in cuts if c is not None) / total})
    return out


def _hops(args) -> dict | None:
    """The ball hops of ``--from-chain`` (None without it); its grid replaces ``--sides``."""
    save_lower = getattr(args, "save_lower", False)  # (absent: an older Namespace)
    if args.from_chain is None:
        for given, name in ((save_lower, "--save-lower"),
                            (getattr(args, "hop_centres", None), "--hop-centres"),
                            (getattr(args, "fields", None), "--fields")):
            if given:
                from meetingtime import InvalidOptionError
                raise InvalidOptionError(f"{name} is about the hops from a chain: it needs "
                                         "--from-chain")
        return None
    import numpy as np
    from meetingtime.solvers.hopping import check_inner, check_options
    from meetingtime.solvers.problems import build_problem

    from meetingtime import InvalidOptionError
    from meetingtime.io import read_array

    inner = check_inner(getattr(args, "hop_inner", 1.0))
    P = read_array(args.from_chain)  # (.csv or .npy; a clear error for a bad file)
    k = round(float(np.sqrt(P.shape[0])))
    if P.ndim != 2 or P.shape != (k * k, k * k):
        raise InvalidOptionError(f"--from-chain: not a k x k grid's chain: {args.from_chain}")
    check_options(1, args.hop_alpha, None, args.hop_radius)
    prob = build_problem(f"grid:{k}x{k}", "rw")
    res = prob.verify(P)
    if not res.feasible:
        raise InvalidOptionError(f"--from-chain: {args.from_chain} is not a feasible pursuer "
                                 f"of the {k} x {k} grid vs the RW evader")
    args.sides = (k,)
    centres = getattr(args, "hop_centres", None) or ()
    if any(max(rc) >= k for rc in centres):
        raise InvalidOptionError(f"--hop-centres: the nodes of the {k} x {k} grid are "
                                 f"row,col with 0 <= row, col < {k}, not {centres}")
    fields = [str(f) for f in getattr(args, "fields", None) or ()]
    for f in fields:
        if read_array(f).shape != P.shape:
            raise InvalidOptionError(f"--fields: {f} is not a chain of the {k} x {k} grid")
    return {"chain": str(args.from_chain), "radius": args.hop_radius,
            "centres": tuple(r * k + c for r, c in centres), "fields": fields, "n": k * k,
            "rules": getattr(args, "rules", RULES),
            "alpha": args.hop_alpha, "inner": inner, "method": args.method,
            "qp_solver": args.qp_solver,
            "objective": float(res.objective),
            "save": str(args.out / "chains") if save_lower else None}


def _run(args) -> int:
    hops = _hops(args)
    return run_sweep(
        args, "cutoff",
        lambda checkpoint: run_cutoff(args.sides, args.starts, args.workers, not args.quiet,
                                      checkpoint=checkpoint, hops=hops),
        lambda rows, cmd: write_report(rows, args.out, args.starts, args.workers,
                                       command=cmd, best=args.best, hops=hops),
        load_rows)
