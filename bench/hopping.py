r"""``meetingtime bench hopping``: basin hopping against random restarts, under a time budget.

Every configuration (a local method, the hop weight ``α`` of
:func:`solvers.hopping.basin_hopping` — ``α = 1`` is independent random restarts — and the
move: the whole chain mixed with a random one, or the ball move of radius ``r``) runs ``R``
times on each grid, replicate ``r`` from the same start (``solvers.starting_points(problem,
R, seed=0)[r]``) with the same perturbation seed, each run in its own process with a
wall-clock budget ``B`` (``design_pursuer(..., hops=10**6, time_limit=B)``).  Each run
records the time at which its best verified local minimum first came within ``1e-6``
(and within 1 %) of ``F*``, the best verified objective of any run here or the ``--best``
value.  The expected running time to ``F*`` (COCO's ERT for budgeted runs) is

    ERT = (Σ_runs (t_hit if the run hit F*, else the time it used)) / #hits,

the expected wall time until some run of that configuration reaches ``F*``; the ratio of
two configurations' ERTs is a speed-up at equal objective.
"""

from __future__ import annotations

import argparse
import ast
import csv
import hashlib
import math
import statistics
import sys
from concurrent.futures import ThreadPoolExecutor
from datetime import UTC, datetime
from pathlib import Path

from meetingtime import InvalidOptionError
from meetingtime.io import save_chain

from ._report import (
    add_report_arguments,
    budgets_by_side,
    commit,
    grid_sides,
    invocation,
    machine,
    missing_csv,
    positive_int,
    run_row,
    write_csv,
)
from .design import tolerance
from .isolate import forkserver_context
from .kinds import warm_up

__all__ = ["check_from_chain", "hit_time", "patterns_of", "relink_of", "run_hopping", "summarise"]

# (method, qp_solver, hop weight alpha (a tuple: stages), ball radius or None: the whole
# chain mixed, intensification (alpha, patience) or None)
PLAN = (("sqp", "daqp", 0.8, None, None), ("sqp", "daqp", 1.0, None, None),
        ("sqp", "daqp", 0.02, 2, None), ("sqp", "daqp", (1.0, 0.3), None, None),
        ("sqp", "daqp", 1.0, None, (0.5, 15)),
        ("slsqp", "", 0.8, None, None), ("slsqp", "", 1.0, None, None),
        ("slsqp", "", 0.02, 2, None))
BUDGET = {6: 15.0, 8: 40.0, 10: 90.0}  # seconds per run
RTOL, RTOL_MID, RTOL_LOOSE = 1e-6, 1e-3, 1e-2  # targets: F* within these (relative)


def _job(k: int, method: str, qp_solver: str, alpha, radius: int | None, intensify,
         n_runs: int, index: int, budget: float, polish_gap: float = 0.0,
         cutoff: tuple[float, float] | None = None, workers: int = 1,
         save: str | None = None, share: bool = False, chain: str | None = None,
         focus: float = 0.0) -> dict:
    from meetingtime.solvers import design_pursuer, starting_points
    from meetingtime.solvers.problems import build_problem

    from meetingtime.io import read_array

    kw = {"qp_solver": qp_solver} if qp_solver else {}
    inner = inner_of(method)[1]
    relink = relink_of(method)[1]
    method, patterns = patterns_of(method)
    method, portfolio = portfolio_of(method)
    warm_up(method, **kw)
    prob = build_problem(f"grid:{k}x{k}", "rw")
    # with a start library (or ``chain``, --from-chain) every replicate starts from it
    # (replicates differ in their hop seeds); else replicate r from the r-th start of
    # ``starting_points``
    if chain is not None:
        label, x0 = f"chain:{Path(chain).name}", read_array(chain)
    else:
        label, x0 = ("", None) if patterns else starting_points(prob, n_runs, seed=0)[index]
    # workers > 1: that many independent runs at once, the first this replicate's serial run
    res = design_pursuer(prob, method=method, x0=x0, starts=workers, seed=index,
                         portfolio=portfolio, patterns=patterns,
                         tol=tolerance(k),
                         time_limit=budget, hops=10**6, hop_alpha=alpha, hop_radius=radius,
                         hop_intensify=intensify, hop_polish_gap=polish_gap,
                         hop_cutoff=cutoff, workers=workers, hop_share=share,
                         hop_relink=relink, hop_focus=focus, hop_inner=inner, **kw)
    starts = res.extras["starts"]
    # the improvements only: (seconds since the call began, best verified so far), over
    # every start and the relinking: the running minimum of their improvements in time order
    points = [p for s in starts for p in s["improvements"]]
    rl = res.extras.get("relink") if relink else None  # (the ends' relinking only)
    if rl:
        points += [(rl["began"] + h["seconds"], h["best"]) for h in rl["history"]
                   if h["accepted"]]
    traj, low = [], math.inf
    for t, f in sorted(points):
        if f < low:
            traj.append((t, f))
            low = f
    label = label or "+".join(s["start"] for s in starts)
    chain = ""
    if save and res.verification.feasible:  # the best verified chain, to check or reuse
        save_chain(save, res.P)
        chain = Path(save).name
    return {"start": label, "objective": res.objective, "solver_status": res.status,
            "kkt": res.kkt_residual, "feasible": res.verification.feasible,
            "seconds": res.extras["total_seconds"], "hops": sum(s["hops"] for s in starts),
            "accepted": sum(s["accepted"] for s in starts),
            "cut": sum(s["cut"] for s in starts),
            "adopted": sum(s.get("adopted", 0) for s in starts) if share else "",
            "merged": sum(s.get("merged", 0) for s in starts) if share == "merge" else "",
            "trajectory": ";".join(f"{t:.3f}:{f:.10f}" for t, f in traj), "chain": chain,
            # the relinking (hop_relink): "lower/tried" transplants, and the patch sizes
            "relinked": f"{rl['accepted']}/{rl['tried']}" if rl else "",
            "relink_patches": "|".join(str(h["patch"]) for h in rl["history"]) if rl else "",
            # ball hops (hop_radius): "improved/hops" of all the runs, those centred
            # anywhere and those focused on the last improvement's patch (hop_focus)
            "centred": _improved_of(starts, "centred") if radius is not None else "",
            "focused": _improved_of(starts, "focused") if focus else ""}


def _improved_of(starts: list[dict], key: str) -> str:
    """``"a/n"``: the ``key`` hops (``"centred"``, ``"focused"``) of all the starts of a
    call and those that improved on their incumbent."""
    return (f"{sum(s.get(f'{key}_accepted', 0) for s in starts)}/"
            f"{sum(s.get(key, 0) for s in starts)}")


CSV_KEYS = ["grid", "method", "qp_solver", "alpha", "radius", "intensify", "polish_gap",
            "cutoff", "workers", "share", "focus", "index", "start",
            "status", "solver_status", "feasible", "objective", "kkt", "seconds", "hops",
            "accepted", "cut", "adopted", "merged", "trajectory", "chain", "relinked",
            "relink_patches", "centred", "focused",
            "wall_seconds", "error"]


def inner_of(method: str) -> tuple[str, float]:
    """A plan's method cell as ``(the cell without its inner-weight suffix, hop_inner)``:
    ``"sqp-lbfgs@folded%0.8"`` is ``("sqp-lbfgs@folded", 0.8)`` (``design_pursuer(...,
    hop_inner=0.8)``: ball hops redraw the flows within their ball with weight 0.8,
    :class:`solvers.hopping.BallPerturbation`), a cell without ``%`` has ``1``.  The
    suffix comes last (after any ``&F``)."""
    from meetingtime.solvers.hopping import check_inner

    head, pct, text = method.partition("%")
    if not pct:
        return method, 1.0
    try:
        return head, check_inner(float(text))
    except ValueError:  # (InvalidOptionError is one)
        raise InvalidOptionError(f"'%b' is the inner weight 0 < b <= 1 of the ball hops, "
                                 f"e.g. sqp-lbfgs@folded%0.8, not {method!r}") from None


def relink_of(method: str) -> tuple[str, float]:
    """A plan's method cell as ``(the cell without its relink suffix, hop_relink)``:
    ``"sqp-lbfgs@annuli&0.1"`` is ``("sqp-lbfgs@annuli", 0.1)`` (``design_pursuer(...,
    hop_relink=0.1)``: the last 10 % of the budget relinks the runs' ends,
    :mod:`solvers.relink`), a cell without ``&`` has ``0`` (an inner-weight suffix,
    :func:`inner_of`, left out)."""
    method = inner_of(method)[0]
    head, amp, text = method.partition("&")
    if not amp:
        return method, 0.0
    try:
        share = float(text)
    except ValueError:
        share = math.nan
    if not 0.0 < share < 1.0:
        raise InvalidOptionError(f"'&F' is the share 0 < F < 1 of the budget kept for "
                                 f"relinking, e.g. sqp-lbfgs@annuli&0.1, not {method!r}")
    return head, share


# named method variants of a plan cell (a portfolio joins them with "+")
VARIANTS = {"sqp-no-backoff": ("sqp", {"curvature_backoff": 1.0})}


def patterns_of(method: str) -> tuple[str, str | None]:
    """A plan's method cell as ``(method, start library)``: ``"sqp-lbfgs@annuli"`` is
    ``("sqp-lbfgs", "annuli")`` (``design_pursuer(..., patterns="annuli")``: every
    replicate starts from the library, :mod:`solvers.patterns`), ``"sqp"`` is
    ``("sqp", None)`` (a relink suffix, :func:`relink_of`, left out)."""
    from meetingtime.solvers.patterns import PATTERNS

    method, at, name = relink_of(method)[0].partition("@")
    if at and name not in PATTERNS:
        raise InvalidOptionError(f"unknown start library {name!r} in {method + at + name!r}; "
                                 f"known: {', '.join(sorted(PATTERNS))}")
    return method, (name if at else None)


def portfolio_of(method: str) -> tuple[str, list[dict] | None]:
    """A plan's method cell as ``(design_pursuer method, portfolio)``: ``"sqp"`` is
    ``("sqp", None)``; variants joined by ``+`` (names of
    :data:`VARIANTS` or plain methods, one base method), e.g.
    ``"sqp+sqp-no-backoff"``, are a portfolio, ``("sqp", [{}, {"curvature_backoff":
    1.0}])``: run ``i`` of a configuration with W workers has the variant ``i mod k``."""


    names = method.split("+")
    if len(names) == 1:
        return method, None
    parts = [VARIANTS.get(name, (name, {})) for name in names]
    bases = {base for base, _ in parts}
    if len(bases) != 1 or not all(names):
        raise InvalidOptionError(f"a portfolio joins variants of one method, e.g. "
                                 f"sqp+sqp-no-backoff, not {method!r}")
    return bases.pop(), [dict(opts) for _, opts in parts]


def _radius(value) -> int | tuple[int, ...] | None:
    """The ball radius of a row (``None``, or an empty CSV cell: the whole-chain move), or
    mixed radii (a tuple, or a cell ``"4|2"``; :func:`solvers.hopping.check_radius`)."""
    from meetingtime.solvers.hopping import check_radius

    if value in (None, ""):
        return None
    if isinstance(value, str):
        value = [int(v) for v in value.strip().strip("()").replace("|", ",").split(",")
                 if v.strip()]
    return check_radius(value)


def _focus(value) -> float:
    """A configuration's focus (``hop_focus``): 0 for ``None`` or an empty CSV cell (older
    CSVs have none)."""
    from meetingtime.solvers.hopping import check_focus

    return 0.0 if value in (None, "") else check_focus(value)


def _radius_cell(value) -> str:
    """A configuration's radius as a CSV cell (``""``, ``"4"``, mixed ``"4|2"``)."""
    from meetingtime.solvers.hopping import format_radius

    return format_radius(_radius(value))


def _intensify(value):
    """A configuration's intensification: ``None`` (or an empty CSV cell), one polish
    ``(alpha, patience, radius)`` (from a tuple, or a cell ``"0.5/15"``, ``"0.02/15/4"``
    or ``"(0.5, 15)"``; no radius: the whole-chain move), or several, in turn, as a tuple
    of these (from a tuple of tuples, or a cell ``"0.02/15/4+0.5/15"``)."""
    from meetingtime.solvers.hopping import check_intensify, parse_intensify

    if value in (None, ""):
        return None
    if isinstance(value, str) and value.strip().startswith("("):  # a tuple written out
        import ast

        try:
            value = ast.literal_eval(value.strip())
        except (ValueError, SyntaxError):
            raise InvalidOptionError(f"not an intensification: {value!r}") from None
    elif isinstance(value, str):  # "0.5/15", "0.02/15/4+0.5/15"
        return parse_intensify(value, sep="/")
    return check_intensify(value)


def _gap(value) -> float:
    """A configuration's polish gap (``hop_polish_gap``): 0 for ``None`` or an empty CSV
    cell (older CSVs have none)."""
    return 0.0 if value in (None, "") else float(value)


def _cutoff(value) -> tuple | None:
    """A configuration's cutoff (``hop_cutoff``): ``None`` (or an empty CSV cell: older
    CSVs have none), or ``(δ, κ)`` (``(δ, κ, "polish")``: the polishes' solves only) from
    a tuple or a cell ``"0.01/0.001"`` (``"0/0.001/polish"``; tiers
    ``"1e-4/1e-3;1e-5/1e-5"``; a trend tier ``"0/inf/5"``; or the tuple written out,
    ``"(0.01, 0.001)"``,
    ``"((0.0001, 0.001), (1e-05, 1e-05))"``, as the CSVs hold it)."""
    from meetingtime.solvers.cutoff import check_cutoff, parse_cutoff

    if value in (None, ""):
        return None
    if isinstance(value, str):
        text = value.strip()
        if not text.startswith("("):
            return parse_cutoff(text, "/")
        try:  # (a trend tier's kappa may be inf, which is no literal: 1e999 reads as inf)
            return check_cutoff(ast.literal_eval(text.replace("inf", "1e999")))
        except (ValueError, SyntaxError, TypeError):
            raise InvalidOptionError(f"not a cutoff: {value!r}") from None
    return check_cutoff(value)


def _cutoff_cell(value) -> str:
    from meetingtime.solvers.cutoff import format_cutoff

    return format_cutoff(_cutoff(value), "/")


def _workers(value) -> int:
    """A configuration's worker processes per run: 1 for ``None`` or an empty CSV cell
    (older CSVs have none)."""
    return 1 if value in (None, "") else int(value)


def _share(value) -> bool | str:
    """Whether a configuration's workers share their incumbent (``hop_share``): a bool or
    ``"merge"`` (adopted chains relinked with the incumbent), or a CSV cell (``"True"``,
    ``"merge"``; empty or absent in older CSVs: no)."""
    if str(value) == "merge":
        return "merge"
    return value is True or str(value) == "True"


def _conf(c: tuple) -> tuple:
    """A plan entry ``(method, qp, alpha, radius, intensify[, polish_gap[, cutoff[,
    workers[, share[, focus]]]]])`` normalised, with its polish gap (0 when left out),
    cutoff (``None``), workers (1), share (``False``) and focus (0)."""
    m, q, a, rad, it, *rest = c
    rest += [None] * (5 - len(rest))
    return (m, q, _alpha(a), _radius(rad), _intensify(it), _gap(rest[0]), _cutoff(rest[1]),
            _workers(rest[2]), _share(rest[3]), _focus(rest[4]))


def _intensify_cell(value) -> str:
    from meetingtime.solvers.hopping import polishes_of

    return "+".join(f"{a:g}/{p}" + ("" if r is None else f"/{r}")
                    for a, p, r in polishes_of(_intensify(value)))


def _cells(r: dict) -> dict:
    """A row with its configuration cells as a run writes them (``"6|4"``, ``""``), also
    for a row :func:`load_rows` parsed (``(6, 4)``, ``0.0``): a kept or re-reported row is
    written back as it was read."""
    g, fo, sh = _gap(r.get("polish_gap")), _focus(r.get("focus")), _share(r.get("share"))
    return {**r, "radius": _radius_cell(r.get("radius")),
            "intensify": _intensify_cell(r.get("intensify")), "polish_gap": g or "",
            "cutoff": _cutoff_cell(r.get("cutoff")), "share": sh or "", "focus": fo or ""}


def _alpha(value) -> float | tuple[float, ...]:
    """A configuration's hop weight: a float, or a tuple of stage weights (from a tuple, a
    list, or a CSV cell ``"(1.0, 0.3)"``)."""
    from meetingtime.solvers.hopping import alphas_of

    if isinstance(value, str):
        value = [v for v in value.strip().strip("()").replace("|", ",").split(",")
                 if v.strip()]
    vals = alphas_of(value)  # InvalidOptionError (a ValueError) for a non-number
    if not vals:
        raise InvalidOptionError("hop alpha: give at least one stage weight")
    return vals[0] if len(vals) == 1 else vals


def _key(r: dict) -> tuple:
    return (int(str(r["grid"]).split("x")[0]), r["method"], r["qp_solver"], _alpha(r["alpha"]),
            _radius(r.get("radius")), _intensify(r.get("intensify")),
            _gap(r.get("polish_gap")), _cutoff(r.get("cutoff")), _workers(r.get("workers")),
            _share(r.get("share")), _focus(r.get("focus")), int(r["index"]))


def run_hopping(sides=tuple(BUDGET), n_runs: int = 5, budget: dict | None = None,
                workers: int = 1, progress: bool = True, checkpoint: Path | None = None,
                plan=PLAN, done: list[dict] | None = None,
                save_chains: Path | None = None, from_chain: str | None = None
                ) -> list[dict]:
    """One row per (grid, configuration, replicate); ``workers`` runs at a time.  Every row
    of ``done`` (an earlier run's, same starts and seeds) is kept, and not rerun.  With
    ``save_chains`` (a folder) each run's best verified chain is written there as CSV,
    ``{grid}_{configuration hash}_{replicate}.csv``, named in the row's ``chain``.  With
    ``from_chain`` (a chain's file, :func:`check_from_chain`) every run starts from that
    chain (``design_pursuer(..., x0=P)``; with W workers the others from the first
    ``starting_points``), replicate r with hop seed r."""
    budget = {**BUDGET, **(budget or {})}
    start = None if from_chain is None else f"chain:{Path(from_chain).name}"

    def foreign(r: dict) -> bool:  # a kept row from another chain, or from none
        s = str(r.get("start", ""))
        return s != start if start is not None else s.startswith("chain:")

    other = [r for r in done or [] if foreign(r)]
    if other:  # (rows of another start would be kept as if they were this run's)
        raise InvalidOptionError(
            f"--merge: a row starts from {other[0].get('start')!r}, this run from "
            f"{start or 'the starts of starting_points or a library'}")
    ctx = forkserver_context()
    jobs = [(k, *_conf(c), i) for k in sides for c in plan for i in range(n_runs)]
    kept = {_key(r): r for r in done or []}
    rows: list[dict] = [_cells(r) for r in kept.values()]  # (written as this run's rows)

    if save_chains is not None:
        Path(save_chains).mkdir(parents=True, exist_ok=True)

    def one(job):
        k, m, q, a, rad, it, g, cut, w, sh, fo, i = job
        save = None
        if save_chains is not None:  # (the tag of an unshared or unfocused one as before
            # sharing or focus existed)
            conf = job[1:-1] if fo else job[1:-2] if sh else job[1:-3]
            tag = hashlib.sha1(repr(conf).encode()).hexdigest()[:8]
            save = str(Path(save_chains) / f"{k}x{k}_{tag}_{i}.csv")
        row = run_row(_job, k, m, q, a, rad, it, n_runs, i, budget[k], g, cut, w, save, sh,
                      from_chain, fo,
                      key=_cells({"grid": f"{k}x{k}", "method": m, "qp_solver": q,
                                  "alpha": a, "radius": rad, "intensify": it,
                                  "polish_gap": g, "cutoff": cut, "workers": w,
                                  "share": sh, "focus": fo, "index": i}),
                      time_limit=2 * budget[k] + 60, context=ctx, rows=rows,
                      checkpoint=checkpoint, csv_keys=CSV_KEYS)
        if progress:
            tag = "/merge" if sh == "merge" else "/share" if sh else ""
            print(f"{row['grid']:6s} {m:6s}{f'*{w}' if w > 1 else ''}{tag} "
                  f"a={a!s:<10} "
                  f"r={_radius_cell(rad) or None!s:4s}{f'^{fo:g}' if fo else ''} "
                  f"i={_intensify_cell(it) or '-':6s}{f'~{g:g}' if g else ''}"
                  f"{'!' + _cutoff_cell(cut) if cut else ''} {i:3d} "
                  f"{row['status']:7s} "
                  f"{row.get('hops', '')!s:>4} hops {row['seconds']:7.1f} s "
                  f"{row.get('objective', math.nan):.8f}", flush=True)
        return row

    with ThreadPoolExecutor(max_workers=workers) as pool:
        list(pool.map(one, [j for j in jobs if j not in kept]))
    configs = [_conf(c) for c in (*PLAN, *plan)]

    def order(r):  # by grid, then the configurations in PLAN's order, then replicate
        k, *c, i = _key(r)
        c = tuple(c)
        return (k, configs.index(c) if c in configs else len(configs), str(c), i)

    return sorted(rows, key=order)


def trajectory(row: dict) -> list[tuple[float, float]]:
    text = row.get("trajectory") or ""
    return [(float(t), float(f)) for t, f in (p.split(":") for p in text.split(";") if p)]


def hit_time(row: dict, target: float) -> float:
    """Seconds until the run's best verified minimum was ``<= target`` (inf if never)."""
    if row["status"] != "ok" or not row.get("feasible"):
        return math.inf
    return next((t for t, f in trajectory(row) if f <= target), math.inf)


def _ert(rows: list[dict], target: float) -> tuple[int, float]:
    hits = [hit_time(r, target) for r in rows]
    n = sum(math.isfinite(h) for h in hits)
    used = sum(h if math.isfinite(h) else float(r["seconds"])
               for h, r in zip(hits, rows, strict=True))
    return n, (used / n if n else math.inf)


def summarise(rows: list[dict], best: dict | None = None) -> tuple[dict, list[dict]]:
    """``(F* per grid, one summary per (grid, method, qp_solver, alpha, radius,
    intensify, polish_gap, cutoff))``."""
    fstar = dict(best or {})
    for r in rows:
        if r["status"] == "ok" and r.get("feasible") and math.isfinite(float(r["objective"])):
            fstar[r["grid"]] = min(fstar.get(r["grid"], math.inf), float(r["objective"]))
    out = []
    def config(r):
        return (r["grid"], r["method"], r["qp_solver"], r["alpha"], _radius(r.get("radius")),
                _intensify(r.get("intensify")), _gap(r.get("polish_gap")),
                _cutoff(r.get("cutoff")), _workers(r.get("workers")), _share(r.get("share")),
                _focus(r.get("focus")))

    for key in dict.fromkeys(config(r) for r in rows):
        rs = [r for r in rows if config(r) == key]
        f = fstar[key[0]]
        hits, ert = _ert(rs, f * (1 + RTOL))
        hits_m, ert_m = _ert(rs, f * (1 + RTOL_MID))
        hits_l, ert_l = _ert(rs, f * (1 + RTOL_LOOSE))
        objs = sorted(float(r["objective"]) for r in rs
                      if r["status"] == "ok" and r.get("feasible"))
        out.append({"grid": key[0], "method": key[1], "qp_solver": key[2], "alpha": key[3],
                    "radius": key[4], "intensify": key[5], "polish_gap": key[6],
                    "cutoff": key[7], "workers": key[8], "share": key[9], "focus": key[10],
                    "focused": _improved(rs, "focused"),
                    "centred": _improved(rs, "centred"),
                    "others": _others(rs),
                    "mean_cut": statistics.fmean(int(r.get("cut") or 0) for r in rs),
                    "runs": len(rs), "hits": hits, "ert_seconds": ert, "hits_mid": hits_m,
                    "ert_mid_seconds": ert_m, "hits_loose": hits_l, "ert_loose_seconds": ert_l,
                    "longest_seconds": max(float(r["seconds"]) for r in rs),
                    "mean_hops": statistics.fmean(int(r.get("hops") or 0) for r in rs),
                    "best": objs[0] if objs else math.nan,
                    "median": statistics.median(objs) if objs else math.nan,
                    "worst": objs[-1] if objs else math.nan})
    return fstar, out


def _tier_text(tier: tuple) -> str:
    """A cutoff tier in words (``_globalisation``)."""
    d, kappa, *trend = tier
    at = "" if kappa == math.inf else f"at KKT <= {kappa:g} "
    if trend:
        return (f"{at}where F less {trend[0]:g} x its largest decrease in the last 3 "
                f"iterations stays above (1 + {d:g}) x")
    return f"{at}above (1 + {d:g}) x"


def _globalisation(alpha, radius: int | None = None, intensify=None,
                   polish_gap: float = 0.0, cutoff=None, focus: float = 0.0) -> str:
    alpha = _alpha(alpha)
    if focus:
        return (f"{_globalisation(alpha, radius, intensify, polish_gap, cutoff)}, each "
                f"hop centred with probability {focus:g} on a node the last improvement "
                f"changed (hop_focus={focus:g})")
    if cutoff is not None:
        from meetingtime.solvers.cutoff import cutoff_tiers

        tiers, scope = cutoff_tiers(_cutoff(cutoff))
        which = "the polishes' solves" if scope == "polish" else "solves"
        at = ", ".join(_tier_text(t) for t in tiers)
        return (f"{_globalisation(alpha, radius, intensify, polish_gap)}, {which} cut {at} "
                f"the incumbent")
    if intensify is not None:
        from meetingtime.solvers.hopping import polishes_of

        polishes = [("hopping" if r is None else f"ball hopping r={r}") + f" α={a:g} "
                    f"(patience {p})" for a, p, r in polishes_of(_intensify(intensify))]
        turn = ", in turn" if len(polishes) > 1 else ""
        near = (f" and each minimum within {100 * polish_gap:g} % of it (once)"
                if polish_gap else "")
        return (f"{_globalisation(alpha, radius)}, each new best{near} polished by "
                f"{', then '.join(polishes)}{turn}")
    if isinstance(alpha, tuple):  # stages
        return ", then ".join(_globalisation(a, radius) for a in alpha)
    if radius is not None:
        return f"ball hopping r={_radius_cell(radius)} α={alpha:g}"
    return "restarts" if alpha == 1 else f"hopping α={alpha:g}"


def _cut_note(s: dict) -> str:
    """`` (c cut)``: the mean number of solves cut per run, for a configuration with a
    cutoff; ``, a of f focused improved``: the focused hops of all its runs (``hop_focus``)
    and those that improved, and of the others (centred anywhere)."""
    cut = f"{s['mean_cut']:.1f} cut" if s.get("cutoff") else ""
    fo, ce, ot = s.get("focused"), s.get("centred"), s.get("others")
    foc = f"{fo[0]} of {fo[1]} focused improved" if fo else ""
    if fo and ot:
        foc += f", {ot[0]} of {ot[1]} others"
    elif ce and not fo:
        foc = f"{ce[0]} of {ce[1]} ball hops improved"
    text = ", ".join(t for t in (cut, foc) if t)
    return f" ({text})" if text else ""


def _others(rows: list[dict]) -> tuple[int, int] | None:
    """``(improved, hops)``: the ball hops not focused (``centred`` less ``focused``) of
    the rows that have both cells (older rows have no ``centred``); ``None`` if none."""
    both = [r for r in rows if r.get("centred") and r.get("focused")]
    ce, fo = _improved(both, "centred"), _improved(both, "focused")
    return None if ce is None or fo is None else (ce[0] - fo[0], ce[1] - fo[1])


def _improved(rows: list[dict], key: str) -> tuple[int, int] | None:
    """``(improved, hops)``: the ``key`` hops of ``rows`` (their ``centred`` or
    ``focused`` cells, ``"a/n"``) and those that improved; ``None`` when no row has
    one (older CSVs)."""
    cells = [str(r.get(key) or "") for r in rows]
    pairs = [tuple(int(v) for v in c.split("/")) for c in cells if c]
    if not pairs:
        return None
    return sum(a for a, _ in pairs), sum(f for _, f in pairs)


def _label(s: dict) -> str:
    base, patterns = patterns_of(s["method"])
    variants = base.split("+")
    method = portfolio_of(base)[0]
    name = f"{method} ({s['qp_solver']})" if s["qp_solver"] else method
    if patterns:
        name += f" from the {patterns} starts"
    if len(variants) > 1:
        name += f" portfolio {', '.join(variants)} (run j: variant j mod {len(variants)})"
    w = _workers(s.get("workers"))
    sh = _share(s.get("share"))
    name += "" if w == 1 else (f" x {w} runs at once sharing their incumbent, an adopted "
                               f"chain relinked with the run's own (workers={w}, "
                               "hop_share='merge')" if sh == "merge" else
                               f" x {w} runs at once sharing their incumbent (workers={w}, "
                               "hop_share)" if sh else
                               f" x {w} independent runs at once (workers={w})")
    glob = _globalisation(s["alpha"], s["radius"], s.get("intensify"), s.get("polish_gap", 0.0),
                          s.get("cutoff"), _focus(s.get("focus")))
    relink = relink_of(s["method"])[1]
    tail = (f", the last {100 * relink:g} % of the budget relinking the runs' ends "
            f"(hop_relink={relink:g})" if relink else "")
    inner = inner_of(s["method"])[1]
    tail += (f", the flows within the ball redrawn with weight β = {inner:g} "
             f"(hop_inner={inner:g})" if inner != 1.0 else "")
    return f"{name} {glob}{tail}"


def write_report(rows: list[dict], out: Path, n_runs: int, workers: int,
                 command: str | None = None, best: dict | None = None) -> None:
    out.mkdir(parents=True, exist_ok=True)
    write_csv([_cells(r) for r in rows], out / "hopping.csv", keys=CSV_KEYS)
    fstar, summ = summarise(rows, best)
    L = ["# Basin hopping against random restarts, with a time budget", "",
         f"Generated by `{command or f'meetingtime bench hopping --out {out}'}` on "
         f"{datetime.now(UTC):%Y-%m-%d %H:%M UTC}, commit `{commit()}`.",
         f"Machine: {machine()}; {workers} run(s) at a time, each in its own process "
         "(BLAS threads as `design_pursuer` sets them: one up to n = 100 and in each worker "
         "of a run with W workers). Grid k x k vs the RW evader, pi_p = pi_e, KKT tolerance "
         "1e-8 (1e-6 from 20 x 20 up, as in design.md). Each configuration runs R times per "
         f"grid (`runs`; R = {n_runs} in the last run); "
         "replicate r starts from "
         "`solvers.starting_points(problem, R, seed=0)[r]` with hop seed r, the same for "
         "every configuration (`from the annuli starts`, plan `method@annuli`: every "
         "replicate from the start library instead, `design_pursuer(..., patterns="
         "'annuli')`, `solvers.patterns`: run j of W starts from the library's chain j, the "
         "other chains are dealt out in turn as the runs' first restarts, never cut; the "
         "replicates differ in their hop seeds r only"
         + ("; `--from-chain`: every replicate from the chain its rows' `start` names, "
            "`design_pursuer(..., x0=P)`, the same for every configuration"
            if any(str(r.get("start", "")).startswith("chain:") for r in rows) else "")
         + "). `hopping α` is "
         "`design_pursuer(..., hops=10**6, "
         "hop_alpha=α, time_limit=budget)` (monotonic basin hopping, "
         "`solvers.hopping`); `restarts` is the same with α = 1 (each hop a new random "
         "chain); `ball hopping r α` adds `hop_radius=r` (each hop redraws the flows within "
         "graph distance r of a random node and mixes α of a random chain in elsewhere; "
         "`r=4|2`: `hop_radius=(4, 2)`, each hop's radius drawn from these, uniformly); "
         "`restarts, then hopping α=0.3` is `hop_alpha=(1, 0.3)`: restarts for half the "
         "budget, then hopping from the best of them (`solvers.hopping."
         "staged_basin_hopping`); `each new best polished by hopping α=a (patience p)` "
         "adds `hop_intensify=(a, p)`: every new best minimum is first searched around by "
         "hops of weight a until p in a row fail (iterated local search); `ball hopping "
         "r=…` polishes by ball hops, and `…, then …, in turn` runs the polishes in turn, "
         "back to the first after any that lowers the minimum, until each fails (variable "
         "neighbourhood descent); `solves cut at KKT <= k above (1 + d) x the incumbent` adds "
         "`hop_cutoff=(d, k)` (a local solve stops at its first iterate with KKT residual "
         "<= k whose objective is above (1 + d) times the incumbent's; `(c cut)`: such "
         "solves per run, counted in the hops; `the polishes' solves cut …`: "
         "`hop_cutoff=(d, k, 'polish')`, the restarts uncut); "
         "`x W independent runs at once (workers=W)` "
         "is `design_pursuer(..., starts=W, workers=W)`: W hopping runs in worker processes "
         "(one BLAS thread each), the first from replicate r's start with hop seed (r, 0) "
         "as a single run, runs j = 1..W-1 from the first W - 1 of "
         "`starting_points(problem, W, seed=r)` other than that start, with hop seeds "
         "(r, j); its time, hops and hit times are the call's (process "
         "start-up included), the hops summed over the W runs; `portfolio a, b (run j: "
         "variant j mod k)` adds `portfolio=` (run j's local method is variant j mod k; "
         "`sqp-no-backoff`: SQP with `curvature_backoff=1`). "
         "F* = the best verified objective of any run" +
         (" or the given --best value" if best else "") + "; a hit = the run's best "
         f"verified minimum within {RTOL:g} (and {RTOL_MID:g}, {RTOL_LOOSE:g}) relative of "
         "F*. ERT = "
         "(time to the hit, or the whole run if none, summed over runs) / hits.", "",
         "| grid | F* | configuration | runs | longest run (s) | hops per run | hits | ERT (s) | "
         "hits 0.1 % | ERT 0.1 % (s) | hits 1 % | ERT 1 % (s) | best | median | worst |",
         "|---|---:|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|"]
    for s in summ:
        L.append(f"| {s['grid']} | {fstar[s['grid']]:.6f} | {_label(s)} | {s['runs']} | "
                 f"{s['longest_seconds']:.0f} | {s['mean_hops']:.1f}{_cut_note(s)} | "
                 f"{s['hits']} | "
                 f"{s['ert_seconds']:.1f} | {s['hits_mid']} | {s['ert_mid_seconds']:.1f} | "
                 f"{s['hits_loose']} | {s['ert_loose_seconds']:.1f} "
                 f"| {s['best']:.6f} | {s['median']:.6f} | {s['worst']:.6f} |")
    L += ["", "## SLSQP against SQP with the same globalisation: ERT ratio SLSQP / SQP", ""]
    for grid in dict.fromkeys(s["grid"] for s in summ):
        def glob_of(s):
            return (s["alpha"], s["radius"], s["intensify"], s["polish_gap"], s["cutoff"],
                    _focus(s.get("focus")), _share(s.get("share")), _workers(s.get("workers")))

        for glob in dict.fromkeys(glob_of(s) for s in summ if s["grid"] == grid):
            same = [s for s in summ if s["grid"] == grid and glob_of(s) == glob]
            ours = next((s for s in same if s["method"] == "sqp"), None)
            if ours is None:
                continue
            for s in same:
                if s is ours:
                    continue
                parts = []
                for tag, kk, hk in (("F*", "ert_seconds", "hits"),
                                    ("0.1 %", "ert_mid_seconds", "hits_mid"),
                                    ("1 %", "ert_loose_seconds", "hits_loose")):
                    a, b = ours[kk], s[kk]
                    parts.append(f"to {tag}: " + (
                        f"{b / a:.1f}x ({a:.1f} s vs {b:.1f} s)"
                        if math.isfinite(a) and math.isfinite(b) else
                        "neither reached it" if math.isinf(a) and math.isinf(b) else
                        f"only {s['method']} reached it ({s[hk]}/{s['runs']} runs)"
                        if math.isinf(a) else
                        f"only SQP reached it ({ours[hk]}/{ours['runs']} runs, ERT {a:.1f} s; "
                        f"{s['method']} none in {s['runs']} runs of up to "
                        f"{s['longest_seconds']:.0f} s)"))
                per = (ours["mean_hops"] + 1) / (s["mean_hops"] + 1)
                w = f" ({glob[-1]} workers)" if glob[-1] > 1 else ""
                w += ", sharing" if glob[-2] else ""
                L.append(f"- {grid}, {_globalisation(*glob[:5], focus=glob[5])}{w}: "
                         + "; ".join(parts)
                         + f"; local solves per run {ours['mean_hops'] + 1:.1f} vs "
                         f"{s['mean_hops'] + 1:.1f} ({per:.1f}x)")
    (out / "hopping.md").write_text("\n".join(L) + "\n")


def load_rows(path: Path) -> list[dict]:
    """The rows of a ``hopping.csv`` (this bench's, or an older one without some columns);
    :class:`meetingtime.InvalidOptionError` for a row that does not fit its header or a
    cell that does not parse (not a traceback)."""
    rows = []
    with Path(path).open() as fh:
        for line, r in enumerate(csv.DictReader(fh), start=2):
            if None in r or None in r.values():
                more = "more" if None in r else "fewer"
                raise InvalidOptionError(f"{path}: line {line} has {more} cells than the "
                                         "header (CSVs of different columns concatenated?)")
            try:
                rows.append(_parse_row(dict(r)))
            except KeyError as exc:  # (a column every hopping.csv has)
                raise InvalidOptionError(f"{path}: no column {exc}") from None
            except ValueError as exc:
                raise InvalidOptionError(f"{path}: line {line}: {exc}") from None
    return rows


def _parse_row(r: dict) -> dict:
    """One ``hopping.csv`` row with its numbers and configuration cells parsed."""
    for k in ("objective", "kkt", "seconds", "wall_seconds"):
        r[k] = float(r[k]) if r.get(k) not in (None, "") else math.nan
    r["alpha"] = _alpha(r["alpha"])
    r["index"], r["feasible"] = int(r["index"]), r["feasible"] == "True"
    r["radius"] = _radius(r.get("radius"))  # absent in older CSVs: the whole chain
    r["intensify"] = _intensify(r.get("intensify"))  # (absent in older CSVs: none)
    r["polish_gap"] = _gap(r.get("polish_gap"))  # (absent in older CSVs: 0)
    r["cutoff"] = _cutoff(r.get("cutoff"))  # (absent in older CSVs: none)
    r["workers"] = _workers(r.get("workers"))  # (absent in older CSVs: 1)
    r["share"] = _share(r.get("share"))  # (absent in older CSVs: no)
    r["focus"] = _focus(r.get("focus"))  # (absent in older CSVs: 0)
    return r


def _plan(text: str) -> tuple:
    """``--plan``: configurations
    ``method[/qp][*W[/share]]:alpha[+a/p[/r]...][~gap][!d/k[/polish]][:radius[^focus]]``,
    comma-separated; ``*W`` runs W independent runs at once in worker processes
    (``design_pursuer(..., starts=W, workers=W)``; run the bench itself with ``--workers
    1`` then), ``*W/share`` W runs that share their incumbent (``hop_share=True``;
    ``*W/merge``: ``hop_share="merge"``, an adopted chain relinked with the run's own), stage
    weights joined by ``|``, ``+a/p`` the intensification ``(a, p)`` (``+a/p/r``: by ball
    hops of radius r; several ``+`` polishes run in turn),
    ``~gap`` its polish gap (``hop_polish_gap``), ``!d/k`` the cutoff (``hop_cutoff=(d, k)``;
    ``!d/k/polish``: ``(d, k, "polish")``, the polishes' solves only; tiers joined by ``;``,
    ``!2e-4/1e-3;0/1e-5``: ``((2e-4, 1e-3), (0, 1e-5))``), ``:radius`` the ball move
    (``:4|2``: mixed radii, ``hop_radius=(4, 2)``; ``:4|2^0.5``: centres focused on the
    last improvement's patch with probability 0.5, ``hop_focus=0.5``), ``method@annuli``
    every replicate from the start library ``annuli`` (``design_pursuer(...,
    patterns="annuli")``; the replicates differ in their seeds), ``method&F`` (after
    any ``@library``; with ``*W``, W >= 2) the last share F of the budget relinking the
    W runs' ends (``hop_relink=F``, :mod:`solvers.relink`), ``method%b`` (last, with a
    radius) ball hops that redraw their ball with weight b (``hop_inner=b``)
    (``sqp/daqp:1,sqp/daqp:1|0.3,sqp/daqp:1+0.5/15,sqp/daqp:1+0.02/15/4,
    sqp/daqp:1+0.02/15/4+0.5/15,sqp/daqp:1+0.02/15/4+0.5/15~0.01,slsqp:0.02:2``)."""
    from meetingtime.solvers.hopping import check_inner, check_options

    out = []
    for item in (t for t in text.split(",") if t):
        parts = item.split(":")
        try:
            if len(parts) not in (2, 3) or not parts[0]:
                raise ValueError
            head, star, w_text = parts[0].partition("*")
            w_text, slash, share_text = w_text.partition("/")
            if slash and share_text not in ("share", "merge"):
                raise ValueError("'*W/...' takes 'share' or 'merge' only, e.g. "
                                 "sqp/daqp*2/share:1")
            share = ("merge" if share_text == "merge" else True) if slash else False
            if share and int(w_text) < 2:
                raise ValueError("'*W/share' needs W >= 2 runs to share, e.g. sqp/daqp*2/share:1")
            method, _, qp = head.partition("/")
            portfolio = portfolio_of(patterns_of(method)[0])[1]  # (InvalidOptionError
            # is a ValueError)
            workers = int(w_text) if star else 1
            if relink_of(method)[1] and workers < 2:
                raise ValueError("'&F' relinks the ends of W >= 2 runs at once, e.g. "
                                 "sqp-lbfgs@annuli&0.1/piqp*2:0.02:4")
            if workers < 1:
                raise ValueError("'*W' needs W >= 1 worker processes, e.g. sqp/daqp*2:1")
            if portfolio is not None and workers < len(portfolio):
                raise ValueError(f"a portfolio of {len(portfolio)} variants needs as many "
                                 f"runs at once, e.g. *{len(portfolio)}")
            spec, bang, cut_text = parts[1].partition("!")
            cutoff = _cutoff(cut_text) if bang else None
            if bang and cutoff is None:
                raise ValueError("'!' needs delta/kappa[/polish], e.g. 1!0.01/1e-3")
            spec, tilde, gap_text = spec.partition("~")
            weights, plus, polish = spec.partition("+")
            alpha = _alpha(weights.split("|"))
            intensify = _intensify(polish) if plus else None
            if plus and intensify is None:
                raise ValueError("'+' needs a/p or a/p/r, e.g. 1+0.5/15 or 1+0.02/15/4")
            if tilde and intensify is None:
                raise ValueError("'~gap' needs an intensification, e.g. 1+0.5/15~0.01")
            gap = float(gap_text) if tilde else 0.0
            rad_text, caret, focus_text = (parts[2] if len(parts) == 3 else "").partition("^")
            radius = _radius(rad_text) if len(parts) == 3 else None
            if caret and radius is None:
                raise ValueError("'^q' focuses the centres of ball hops: give a radius "
                                 "first, e.g. sqp/daqp:0.02:4^0.5")
            focus = _focus(focus_text) if caret else 0.0
            check_inner(inner_of(method)[1], radius, intensify)  # ('%b' needs a ball)
            check_options(1, alpha, None, radius, intensify, gap, cutoff, focus)
        except ValueError as exc:
            raise argparse.ArgumentTypeError(
                f"a configuration looks like 'sqp/daqp:1', 'sqp/daqp:1|0.3', "
                f"'sqp/daqp:1+0.5/15', 'sqp/daqp:1+0.02/15/4', "
                f"'sqp/daqp:1+0.02/15/4+0.5/15', 'sqp/daqp:1+0.5/15~0.01', "
                f"'sqp/daqp:1!0.01/1e-3', 'sqp/daqp:1+0.5/15!0/1e-3/polish', "
                f"'sqp/daqp*2:1', 'sqp/daqp*2/share:1+0.5/15' or "
                f"'slsqp:0.02:2' or 'sqp/daqp:0.02:4|2^0.5' "
                f"(method[/qp][*W[/share]]:alpha[+a/p[/r]...][~gap][!d/k[/polish]]"
                f"[:radius[^focus]]), "
                f"not {item!r}"
                + (f" ({exc})" if str(exc) else "")) from None
        out.append((method, qp, alpha, radius, intensify, gap, cutoff, workers, share, focus))
    if not out:
        raise argparse.ArgumentTypeError("--plan: give at least one configuration")
    return tuple(out)


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--out", type=Path, default=Path("bench/results"))
    p.add_argument("--runs", type=positive_int, default=5)
    p.add_argument("--sides", type=grid_sides, default=tuple(BUDGET))
    p.add_argument("--budget", type=budgets_by_side, default={},
                   help="seconds per run by grid side, e.g. '8=40,10=90'")
    p.add_argument("--workers", type=positive_int, default=1)
    p.add_argument("--plan", type=_plan, default=PLAN,
                   help="configurations to run (default: all), e.g. "
                        "'sqp/daqp:1,sqp/daqp:1|0.3,sqp/daqp:1+0.5/15,slsqp:0.02:2' "
                        "(method[/qp][*W[/share]]:alpha[+a/p...][~gap][!d/k[/polish]]"
                        "[:radius[^focus]]; "
                        "*W: W independent runs at once in worker processes; *W/share: "
                        "sharing their incumbent)")
    p.add_argument("--merge", default=None,
                   help="hopping.csv of an earlier run: its rows are kept, not rerun")
    p.add_argument("--save-chains", action="store_true",
                   help="write each run's best verified chain to OUT/chains/ (CSV)")
    p.add_argument("--from-chain", type=Path, default=None,
                   help="every run starts from this chain (P_p of the grid, .csv or .npy; "
                        "one --sides, no '@patterns' in the plan): e.g. a walk on the floor "
                        "of a funnel")
    add_report_arguments(p, "hopping")


def check_from_chain(path, sides, plan) -> str:
    """``--from-chain``: the path of a feasible pursuer of the one grid of ``sides`` vs the
    RW evader; raise :class:`meetingtime.InvalidOptionError` otherwise, or if a plan's
    method starts from a library (``@patterns``: it would ignore the chain)."""
    from meetingtime.solvers.problems import build_problem

    from meetingtime.io import read_array

    if len(sides) != 1:
        raise InvalidOptionError(f"--from-chain: one grid side (--sides K), not {sides}")
    k = sides[0]
    P = read_array(path)  # (.csv or .npy; a clear error for a bad file)
    if P.shape != (k * k, k * k):
        raise InvalidOptionError(f"--from-chain: {path} is not a chain of the {k} x {k} "
                                 f"grid (shape {P.shape})")
    if not build_problem(f"grid:{k}x{k}", "rw").verify(P).feasible:
        raise InvalidOptionError(f"--from-chain: {path} is not a feasible pursuer of the "
                                 f"{k} x {k} grid vs the RW evader")
    if any(patterns_of(c[0])[1] for c in plan):
        raise InvalidOptionError("--from-chain: every run starts from the chain; a plan "
                                 "method with '@patterns' would start from its library")
    return str(path)


def _run(args) -> int:
    cmd = invocation("hopping")
    if missing_csv("hopping", args.from_csv, args.merge):
        return 2
    if args.from_csv:
        rows = load_rows(args.from_csv)
    else:
        sides = args.sides
        missing = [k for k in sides if k not in {**BUDGET, **args.budget}]
        if missing:
            print(f"meetingtime bench hopping: error: no budget for side(s) {missing}; "
                  "give --budget", file=sys.stderr)
            return 2
        chain = None if args.from_chain is None else \
            check_from_chain(args.from_chain, sides, args.plan)
        args.out.mkdir(parents=True, exist_ok=True)
        rows = run_hopping(sides, args.runs, args.budget, args.workers, not args.quiet,
                           checkpoint=args.out / "hopping.partial.csv", plan=args.plan,
                           done=load_rows(args.merge) if args.merge else None,
                           save_chains=args.out / "chains" if args.save_chains else None,
                           from_chain=chain)
    write_report(rows, args.out, args.runs, args.workers, command=cmd, best=args.best)
    print(f"report: {args.out / 'hopping.md'}")
    return 0
