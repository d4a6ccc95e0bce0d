r"""``meetingtime bench relink``: where local minima differ, and what each difference costs.

For a chain ``A`` (``--chain``) and each other chain ``B`` (``--others``), on one graph
against one evader: the number of nodes whose most likely successor differs
(:func:`solvers.relink.direction_field`: 0 when the two minima share their lanes), the
patches where their rows differ (:func:`solvers.relink.difference_patches`), and for each
patch ``S`` one local solve (``--method``, ``--qp-solver``, KKT tolerance ``--tol``, one
BLAS thread) from ``A`` with the rows of ``B`` on ``S`` (:func:`solvers.relink.transplant`),
independently of the other patches.  ``change`` is the solve's objective relative to
``F_A``: below 0, a lower minimum than ``A`` (its chain kept with ``--save-lower``).  The
report sets the sum of the patches' changes against ``(F_B - F_A) / F_A``: equal when the
objective is additive over the patches, which is what relinking
(``design_pursuer(..., hop_relink=f)``) counts on.

``--regions`` (grids) moves given regions of ``B`` instead of the patches: ``r,c:R`` the
nodes within graph distance ``R`` of node ``(r, c)``, ``r0-r1,c0-c1`` a rectangle of rows
and columns (a region that moves a minimum's lanes but not all of its other differences:
one funnel's inner patch carried into another chain).  ``--time-limit`` bounds each
solve (status ``time_limit``), and ``--fields`` compares each solve's end with other
chains by direction field (column ``fields``: per chain, the nodes whose most likely
successor differs; 0 where the end has that chain's lanes).

Every objective is recomputed by the core evaluator (``problem.verify``) and a result is
used only if feasible.
"""

from __future__ import annotations

import csv
import time
from datetime import UTC, datetime
from pathlib import Path

import numpy as np

from meetingtime import InvalidOptionError

from ._report import commit, invocation, machine, positive_seconds, write_csv
from .cutoff import chain_fields, field_counts, field_text

__all__ = ["relink_rows", "write_report"]

KEYS = ["chain", "other", "F_chain", "F_other", "field_differs", "patch", "region", "size",
        "rows", "cols", "objective", "change", "status", "kkt", "feasible", "seconds", "saved",
        "fields"]


def parse_regions(text: str) -> tuple[tuple, ...]:
    """``'r,c:R;r0-r1,c0-c1'`` as ``(("ball", r, c, R), ("rect", r0, r1, c0, c1))``."""
    out = []
    for spec in (t.strip() for t in text.split(";")):
        if not spec:
            continue
        try:
            if ":" in spec:
                node, radius = spec.split(":")
                r, c = (int(v) for v in node.split(","))
                out.append(("ball", r, c, int(radius)))
            else:
                rows, cols = spec.split(",")
                (r0, r1), (c0, c1) = ((int(v) for v in t.split("-")) for t in (rows, cols))
                out.append(("rect", r0, r1, c0, c1))
        except ValueError:
            raise InvalidOptionError(
                f"--regions: {spec!r} is neither 'row,col:radius' nor 'r0-r1,c0-c1'") from None
        if min(out[-1][1:]) < 0 or (out[-1][0] == "rect" and (r0 > r1 or c0 > c1)):
            raise InvalidOptionError(f"--regions: {spec!r}: negative, or an empty range")
    if not out:
        raise InvalidOptionError("--regions: give at least one region")
    return tuple(out)


def region_text(region: tuple) -> str:
    """The ``--regions`` spelling of one parsed region."""
    if region[0] == "ball":
        return f"{region[1]},{region[2]}:{region[3]}"
    return f"{region[1]}-{region[2]},{region[3]}-{region[4]}"


def region_nodes(adjacency: np.ndarray, k: int, region: tuple) -> np.ndarray:
    """The nodes of a parsed region on the ``k x k`` grid (node ``r k + c``), sorted: a
    ball by graph distance (:func:`scipy.sparse.csgraph.shortest_path`), a rectangle by
    rows and columns."""
    from scipy.sparse import csr_array
    from scipy.sparse.csgraph import shortest_path

    if max(region[1:3] if region[0] == "ball" else region[1:]) >= k:
        raise InvalidOptionError(f"--regions: {region_text(region)!r} is off the {k} x {k} "
                                 "grid (rows and columns 0 .. k - 1)")
    if region[0] == "ball":
        _, r, c, radius = region
        d = shortest_path(csr_array(np.asarray(adjacency, float)), unweighted=True,
                          indices=r * k + c)
        return np.flatnonzero(d <= radius)
    _, r0, r1, c0, c1 = region
    return np.array([r * k + c for r in range(r0, r1 + 1) for c in range(c0, c1 + 1)])


def _span(nodes, k: int | None) -> tuple[str, str]:
    """The row and column ranges of a patch on the ``k x k`` grid (``""`` off grids)."""
    if k is None:
        return "", ""
    r, c = np.divmod(np.asarray(nodes), k)
    return f"{r.min()}-{r.max()}", f"{c.min()}-{c.max()}"


def relink_rows(graph: str, evader: str, chains, others: list[str], *,
                method: str = "sqp-lbfgs", qp_solver: str = "piqp", tol: float = 1e-6,
                save_lower: Path | None = None, progress: bool = True, regions=None,
                time_limit: float | None = None, fields=()) -> list[dict]:
    """One row per patch of each pair (module docstring): each of ``chains`` (a path or a
    list of paths) against each of ``others`` but itself; with ``regions`` (parsed by
    :func:`parse_regions`) one row per region instead."""
    from meetingtime.solvers.problems import build_problem

    from meetingtime.io import read_array

    prob = build_problem(graph, evader)

    def feasible(path):
        P = read_array(path)  # (.csv or .npy; a clear error for a bad file)
        if P.shape != (prob.n, prob.n):
            raise InvalidOptionError(f"{path}: not a chain of {graph} ({prob.n} x {prob.n}), "
                                     f"but {P.shape}")
        v = prob.verify(P)
        if not v.feasible:
            raise InvalidOptionError(f"{path} is not a feasible pursuer of {graph} vs "
                                     f"{evader}")
        return P, v

    from meetingtime.solvers.patterns import grid_side

    k = grid_side(prob.adjacency)
    if regions and k is None:
        raise InvalidOptionError(f"--regions are grid nodes: {graph} is not a k x k grid")
    nodes = [(region_text(g), region_nodes(prob.adjacency, k, g)) for g in regions or ()]

    compare = chain_fields({"fields": [str(f) for f in fields]}) if fields else []
    for name, f in compare:
        if f.shape != (prob.n,):
            raise InvalidOptionError(f"--fields: {name} is not a chain of {graph}")
    rows = []
    for chain in [chains] if isinstance(chains, str | Path) else list(chains):
        rows += _pair_rows(prob, chain, [o for o in others if o != chain], feasible,
                           method, qp_solver, tol, save_lower, progress, nodes, time_limit,
                           compare, k)
    return rows


def _pair_rows(prob, chain, others, feasible, method, qp_solver, tol, save_lower,
               progress, regions, time_limit, compare, k) -> list[dict]:
    from meetingtime.solvers import design_pursuer
    from meetingtime.solvers.relink import difference_patches, direction_field, transplant
    from threadpoolctl import threadpool_limits

    P_a, ver = feasible(chain)
    f_a = ver.objective
    rows = []
    for other in others:
        P_b, vb = feasible(other)
        field = int((direction_field(P_a) != direction_field(P_b)).sum())
        patches = regions or [("", S) for S in difference_patches(prob, P_a, P_b)]
        for j, (region, S) in enumerate(patches):
            x0 = transplant(prob, P_a, P_b, S)
            t = time.perf_counter()
            with threadpool_limits(1, user_api="blas"):
                res = design_pursuer(prob, method=method, qp_solver=qp_solver, x0=x0, tol=tol,
                                     time_limit=time_limit)
            seconds = time.perf_counter() - t
            ok = bool(res.verification.feasible and np.isfinite(res.objective))
            change = (res.objective - f_a) / f_a if ok else np.nan
            saved = ""
            if save_lower is not None and ok and change < 0:
                from meetingtime.io import save_chain

                Path(save_lower).mkdir(parents=True, exist_ok=True)
                name = f"{Path(chain).stem}_{Path(other).stem}_patch{j}.csv"
                save_chain(Path(save_lower) / name, res.P)
                saved = name
            r_span, c_span = _span(S, k)
            rows.append({"chain": chain, "other": other, "F_chain": f_a, "F_other": vb.objective,
                         "field_differs": field, "patch": j, "region": region,
                         "size": int(S.size), "rows": r_span, "cols": c_span,
                         "objective": res.objective, "change": change, "status": res.status,
                         "kkt": res.kkt_residual, "feasible": ok, "seconds": seconds,
                         "saved": saved, "fields": field_text(res.P, compare)})
            if progress:
                print(f"{Path(chain).name} <- {Path(other).name}: "
                      f"{'region ' + region if region else 'patch'} {j} ({S.size} "
                      f"nodes, rows {r_span}, cols {c_span}) -> {res.objective:.10f} "
                      f"({change:+.2e}) {seconds:.1f} s",
                      flush=True)
    return rows


def _num(r: dict, key: str) -> float:
    return float(r[key]) if r[key] not in ("", None) else np.nan


def write_report(rows: list[dict], out: Path, header: str = "") -> None:
    """``relink.csv`` and ``relink.md`` in ``out``."""
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    write_csv(rows, out / "relink.csv", KEYS)
    L = ["# Relinking: the patches where two local minima differ", ""]
    if header:
        L += [header, ""]
    L += [__doc__.split("\n\n", 1)[1].strip().replace("``", "`"), "",
          "| chain | other | F (chain) | F (other) | nodes whose successor differs | patch "
          "(region) | nodes | rows | cols | solved from the transplant | status | change "
          "(relative) | s | successors differing from |",
          "|---|---|---:|---:|---:|---|---:|---|---|---:|---|---:|---:|---|"]
    for r in rows:
        region = r.get("region") or ""
        fields = ", ".join(f"`{n}` {d}" for n, d in field_counts(r).items())
        L.append(f"| `{Path(r['chain']).name}` | `{Path(r['other']).name}` | "
                 f"{_num(r, 'F_chain'):.10f} | {_num(r, 'F_other'):.10f} | "
                 f"{r['field_differs']} | {r['patch']}{f' (`{region}`)' if region else ''} | "
                 f"{r['size']} | {r['rows']} | {r['cols']} | {_num(r, 'objective'):.10f} | "
                 f"{r.get('status', '')} | {_num(r, 'change'):+.2e} | "
                 f"{_num(r, 'seconds'):.1f} | {fields} |")
    pairs: dict[tuple, list[dict]] = {}
    for r in rows:
        if not r.get("region"):  # (given regions may overlap: no additivity to test)
            pairs.setdefault((r["chain"], r["other"]), []).append(r)
    if pairs:
        L += ["", "## Additivity: the patches' changes against the whole difference", "",
              "| chain | other | patches | sum of the changes | (F_other - F_chain) / F_chain "
              "| lower than the chain |", "|---|---|---:|---:|---:|---:|"]
    for (a, b), rs in pairs.items():
        total = sum(_num(r, "change") for r in rs)
        diff = (_num(rs[0], "F_other") - _num(rs[0], "F_chain")) / _num(rs[0], "F_chain")
        lower = sum(_num(r, "change") < 0 for r in rs)
        L.append(f"| `{Path(a).name}` | `{Path(b).name}` | {len(rs)} | {total:+.3e} | "
                 f"{diff:+.3e} | {lower} |")
    (out / "relink.md").write_text("\n".join(L) + "\n")


def load_rows(path) -> list[dict]:
    with Path(path).open() as fh:
        return list(csv.DictReader(fh))


def add_arguments(p) -> None:
    p.add_argument("--graph", default="grid:20x20")
    p.add_argument("--evader", default="rw")
    p.add_argument("--chain", required=True,
                   help="the chain A (CSV or .npy); comma-separated: each in turn")
    p.add_argument("--others", required=True,
                   help="comma-separated chains B whose patches are moved into A")
    p.add_argument("--method", default="sqp-lbfgs")
    p.add_argument("--qp-solver", default="piqp")
    p.add_argument("--tol", type=float, default=1e-6)
    p.add_argument("--save-lower", action="store_true",
                   help="write each solve that ends lower than A to OUT/chains/")
    p.add_argument("--regions", default=None,
                   help="grids: move these regions of each other chain instead of the "
                        "patches: 'row,col:radius' (a ball) or 'r0-r1,c0-c1' (a rectangle), "
                        "';'-separated")
    p.add_argument("--time-limit", type=positive_seconds, default=None,
                   help="seconds per transplant's solve (default: none)")
    p.add_argument("--fields", nargs="+", default=(),
                   help="chains to compare each solve's end with by direction field")
    p.add_argument("--from-csv", default=None,
                   help="write the report of a relink.csv without running anything")
    p.add_argument("--out", type=Path, default=Path("bench/results"))
    p.add_argument("-q", "--quiet", action="store_true")


def _run(args) -> int:
    cmd = invocation("relink")
    if args.from_csv:
        if not Path(args.from_csv).is_file():
            raise InvalidOptionError(f"--from-csv: no such CSV file: {args.from_csv}")
        write_report(load_rows(args.from_csv), args.out)
        print(f"report: {args.out / 'relink.md'}")
        return 0
    others = [s for s in args.others.split(",") if s]
    if not others:
        raise InvalidOptionError("--others: give at least one chain")
    chains = [s for s in args.chain.split(",") if s]
    rows = relink_rows(args.graph, args.evader, chains, others, method=args.method,
                       qp_solver=args.qp_solver, tol=args.tol,
                       save_lower=args.out / "chains" if args.save_lower else None,
                       progress=not args.quiet,
                       regions=parse_regions(args.regions) if args.regions else None,
                       time_limit=args.time_limit, fields=args.fields)
    stamp = datetime.now(UTC).strftime("%Y-%m-%d %H:%M UTC")
    header = (f"Generated by `{cmd or 'relink_rows(...)'}` on {stamp}, commit `{commit()}`.  "
              f"Machine: {machine()}; one solve at a time, one BLAS thread; "
              f"{args.graph} vs the {args.evader} evader, `{args.method}` "
              f"({args.qp_solver}), KKT tolerance {args.tol:g}"
              + (f", each solve stopped at {args.time_limit:g} s" if args.time_limit else "")
              + ".")
    write_report(rows, args.out, header)
    print(f"report: {args.out / 'relink.md'}")
    return 0
