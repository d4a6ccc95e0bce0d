"""``meetingtime design``: design a pursuer from the command line."""

from __future__ import annotations

import argparse
import contextlib
import json
import sys
from pathlib import Path

import numpy as np

from meetingtime import PursuerProblem
from meetingtime.cliargs import positive_float, positive_int, positive_seconds
from meetingtime.io import CHAIN_SUFFIXES, load_model, read_array, save_chain, writable_path
from meetingtime.progress import listening

from .api import available_methods, design_pursuer
from .patterns import PATTERNS
from .problems import build_problem


def _gap(text: str) -> float:
    """``--hop-polish-gap``: a number >= 0."""
    try:
        value = float(text)
    except ValueError:
        value = -1.0
    if not (value >= 0 and np.isfinite(value)):
        raise argparse.ArgumentTypeError(f"the polish gap is a number >= 0, not {text!r}")
    return value


def _cutoff(text: str) -> tuple:
    """``--hop-cutoff``: ``DELTA,KAPPA`` or ``DELTA,KAPPA,polish``, tiers joined by ``;``,
    trend tiers ``DELTA,KAPPA,C`` (:func:`solvers.hopping.parse_cutoff`)."""
    from .cutoff import parse_cutoff

    try:
        return parse_cutoff(text, ",")
    except ValueError:  # (InvalidOptionError is one)
        raise argparse.ArgumentTypeError(f"the hop cutoff is DELTA,KAPPA with DELTA >= 0 and "
                                         f"KAPPA > 0, e.g. 0.01,1e-3, or DELTA,KAPPA,polish "
                                         f"to cut the polishes' solves only, tiers joined by ';' "
                                         f"(2e-4,1e-3;0,1e-5), a tier may be a trend tier "
                                         f"DELTA,KAPPA,C (0,inf,10), not {text!r}"
                                         ) from None


def _radius(text: str):
    """``--hop-radius``: one radius, or comma-separated radii (mixed radii, e.g. ``4,2``)."""
    from .hopping import check_radius

    try:
        return check_radius([int(v) for v in text.split(",")])
    except ValueError:  # (InvalidOptionError is one)
        raise argparse.ArgumentTypeError(f"the hop radius is an integer >= 0, or several "
                                         f"comma-separated (4,2), not {text!r}") from None


def _hopping_number(check: str, what: str):
    """An argparse type: a float checked by ``solvers.hopping.<check>``, else the usage
    error ``what``."""

    def parse(text: str) -> float:
        from . import hopping

        try:
            return getattr(hopping, check)(float(text))
        except ValueError:  # (InvalidOptionError is one)
            raise argparse.ArgumentTypeError(f"{what}, not {text!r}") from None

    return parse


#: ``--hop-focus``: a probability ``0 <= q <= 1``
_focus = _hopping_number("check_focus", "the hop focus is a probability, 0 <= q <= 1")
#: ``--hop-inner``: a weight ``0 < β <= 1``
_inner = _hopping_number("check_inner", "the inner weight of a ball hop is 0 < beta <= 1")


def _alphas(text: str):
    """``--hop-alpha``: one weight, or comma-separated stage weights."""
    try:
        vals = [float(v) for v in text.split(",")]
    except ValueError:
        raise argparse.ArgumentTypeError(f"not a number or comma-separated numbers: "
                                         f"{text!r}") from None
    return vals[0] if len(vals) == 1 else tuple(vals)


def _intensify(text: str):
    """``--hop-intensify``: ``ALPHA,PATIENCE[,RADIUS]``, e.g. ``0.5,15`` or ``0.02,15,4``;
    several joined by ``+`` run in turn, e.g. ``0.02,15,4+0.5,15``."""
    from meetingtime.solvers.hopping import parse_intensify

    try:
        return parse_intensify(text)
    except ValueError as exc:  # (InvalidOptionError is a ValueError)
        raise argparse.ArgumentTypeError(
            f"expected ALPHA,PATIENCE[,RADIUS] (e.g. 0.5,15 or 0.02,15,4), or several joined "
            f"by + (0.02,15,4+0.5,15), not {text!r}"
            + (f": {exc}" if "intensify" in str(exc) else "")) from None


def _threads(text: str):
    """``--blas-threads``: ``auto``, ``none`` or a positive integer."""
    if text in ("auto", "none"):
        return None if text == "none" else text
    if text.isdigit() and int(text) > 0:
        return int(text)
    raise argparse.ArgumentTypeError(f"expected 'auto', 'none' or a positive integer, not {text!r}")


def _rtol(text: str) -> float:
    """``--eval-rtol``: a number in (0, 1)."""
    try:
        value = float(text)
    except ValueError:
        value = float("nan")
    if 0.0 < value < 1.0:
        return value
    raise argparse.ArgumentTypeError(f"expected a number in (0, 1), not {text!r}")


def _portfolio(text: str) -> list[dict]:
    """``--portfolio``: a JSON list of option dicts, e.g. ``[{}, {"curvature_backoff": 1}]``
    (``design_pursuer``'s ``portfolio``)."""
    try:
        value = json.loads(text)
    except json.JSONDecodeError:
        value = None
    if not (isinstance(value, list) and value and all(isinstance(e, dict) for e in value)):
        raise argparse.ArgumentTypeError(
            'the portfolio is a JSON list of option dicts, e.g. '
            f"'[{{}}, {{\"curvature_backoff\": 1}}]', not {text!r}")
    return value


def _symmetry(prob: PursuerProblem, name: str | None):
    """The class representative called ``name`` (``--list-symmetries``), or None."""
    from meetingtime import InvalidOptionError
    from meetingtime.symmetry import symmetry_classes

    if name is None:
        return None
    classes = {c.name: c for c in symmetry_classes(prob)}
    if name not in classes:
        raise InvalidOptionError(f"no symmetry class {name!r} for {prob.name}; its classes: "
                                 f"{', '.join(classes) or 'none'} (--list-symmetries)")
    return classes[name]


def _list_symmetries(prob: PursuerProblem) -> int:
    from meetingtime.symmetry import (
        class_members,
        landscape_symmetries,
        relabellings,
        symmetry_classes,
    )

    syms, group = landscape_symmetries(prob), relabellings(prob)
    print(f"{prob.name}: {len(syms)} involutive symmetries of F, by conjugacy class:")
    for c in symmetry_classes(prob, syms, group=group):
        print(f"  {c.name:16s} {len(class_members(prob, c, syms, group=group))} member(s), "
              f"{'with' if c.reversal else 'without'} time reversal, fixes {c.fixed_nodes} "
              f"of {prob.n} nodes, fixed subspace {c.basis.shape[1]} of {prob.m} variables")
    return 0


def _start(prob: PursuerProblem, spec: str) -> np.ndarray:
    """The chain of ``--x0``: a ``.npy``/``.csv`` matrix file (e.g. one ``--save`` wrote)
    or a chain model's name (``meetingtime evaluate``'s), checked to be a stochastic
    matrix on the graph (:func:`meetingtime.cli.load_model`), then balanced to the
    stationary distribution ``π_p`` on its support (Sinkhorn scaling of its flows,
    :func:`solvers.result.restore_feasibility`): a saved design comes back as it was.
    ``annuli:w1-w2-...`` is that chain of the grid's annuli start library
    (:func:`solvers.patterns.annuli_start`, feasible already), ``folded:w-w-m`` and
    ``folded-tongues:w-w-m`` those of the folded library
    (:func:`solvers.patterns.folded_start`), ``field:CHAIN`` the start
    built from the direction field of the chain in the file ``CHAIN``
    (:func:`solvers.patterns.field_start`).  Raise
    :class:`meetingtime.InvalidChainError` if no chain on its support has ``π_p``
    stationary."""
    from meetingtime.errors import InvalidChainError, InvalidOptionError, MeetingTimeError

    from .result import restore_feasibility

    if spec.startswith("field:"):  # the direction field of a chain's file
        from .patterns import field_start

        path = spec.split(":", 1)[1]
        if not Path(path).is_file():
            raise InvalidOptionError(f"--x0 {spec!r}: no such file {path!r} (field:CHAIN, "
                                     "a .npy/.csv chain of the graph)")
        return prob.to_matrix(field_start(prob, read_array(path)))
    if Path(spec).suffix in CHAIN_SUFFIXES and not Path(spec).is_file():
        raise InvalidOptionError(f"--x0: no such file {spec!r}")
    kind, colon, text = spec.partition(":")
    if colon and kind in ("annuli", "folded", "folded-tongues"):  # one chain of a library
        from .patterns import annuli_start, folded_start

        try:
            parts = tuple(int(w) for w in text.split("-"))
        except ValueError:
            raise InvalidOptionError(f"--x0 {spec!r}: the {kind} start is "
                                     f"'{kind}:w1-w2-...', band widths in rings") from None
        x = annuli_start(prob, parts) if kind == "annuli" else \
            folded_start(prob, parts, tongues=kind == "folded-tongues")
        return prob.to_matrix(x)
    P0 = load_model(spec, prob.adjacency)
    try:
        x = restore_feasibility(prob, prob.from_matrix(P0), iters=100_000)
    except MeetingTimeError as exc:  # (a support with an empty row or column of flows)
        raise InvalidChainError(f"--x0 {spec!r}: {exc}") from None
    P = prob.to_matrix(x)
    err = float(np.abs(prob.pi_p @ P - prob.pi_p).max())
    if not err <= 1e-9:
        raise InvalidChainError(f"--x0 {spec!r}: no chain on its support keeps pi_p "
                                f"stationary (after balancing, |pi_p P - pi_p| = {err:.1e})")
    return P


def _cmd(args) -> int:
    if args.save:
        writable_path(args.save)  # a bad path is an error now, not after the solve
    prob = build_problem(args.graph, args.evader, args.pi_p)
    prob.method = args.eval_method
    if args.eval_rtol is not None:
        prob.eval_rtol = args.eval_rtol
    if args.list_symmetries:
        return _list_symmetries(prob)
    extra = {}
    if args.symmetry is not None:
        extra["symmetry"] = _symmetry(prob, args.symmetry)
    with _progress(args, starts=args.starts):
        res = _design(prob, args, extra)
    if args.save:
        save_chain(args.save, res.P)
    if args.json:
        out = res.summary()
        out["P"] = res.P.tolist()
        out["starts"] = res.extras.get("starts", [])
        out["evaluation"] = res.extras.get("evaluation", {})
        if "hopping" in res.extras:  # every local solve: objective, status, time, accepted
            out["hopping"] = res.extras["hopping"]
        if "relink" in res.extras:  # every transplant: patch, objective, accepted
            out["relink"] = res.extras["relink"]
        print(json.dumps(out, default=float))
        return 0
    v = res.verification
    print(f"{prob.name}: n = {prob.n}, {prob.m} edge variables")
    print(f"method {res.method}" + (f" (QP backend {res.qp_solver})" if res.qp_solver else "")
          + f", {len(res.extras.get('starts', []))} start(s)"
          + (f" in {res.extras['workers']} worker processes" if "workers" in res.extras else "")
          + f", best from {res.start!r}"
          + (f", {res.extras['hopping']['hops']} hop(s) "
             f"({res.extras['hopping']['accepted']} improved"
             + (f", {res.extras['hopping']['cut']} cut" if args.hop_cutoff else "") + ")"
             if "hopping" in res.extras else "")
          + (f", {sum(s.get('adopted', 0) for s in res.extras['starts'])} solve(s) from "
             "the shared incumbent" if args.hop_share else "")
          + (f", relinked: {res.extras['relink']['accepted']} of "
             f"{res.extras['relink']['tried']} transplant(s) lower"
             if "relink" in res.extras else ""))
    print(f"mean meeting time {res.objective:.10g}  (status {res.status}, KKT residual "
          f"{res.kkt_residual:.1e}, feasible {v.feasible})")
    print(f"time {res.wall_seconds:.3f} s: evaluation {res.eval_seconds:.3f} s, "
          f"QP {res.qp_seconds:.3f} s, other {res.overhead_seconds:.3f} s "
          f"(best start; {res.iterations} iterations, {res.qp_solves} QPs); all starts "
          f"{res.extras.get('total_seconds', res.wall_seconds):.3f} s")
    if args.save:
        print(f"saved P_p to {args.save}")
    return 0



def _design(prob, args, extra):
    """``design_pursuer`` with the command line's options."""
    return design_pursuer(
        prob, method=args.method, qp_solver=args.qp_solver, starts=args.starts,
        seed=args.seed, tol=args.tol, x0=None if args.x0 is None else _start(prob, args.x0),
        time_limit=args.time_limit, blas_threads=args.blas_threads, hops=args.hops,
        hop_alpha=args.hop_alpha, hop_patience=args.hop_patience, hop_radius=args.hop_radius,
        hop_intensify=args.hop_intensify, hop_polish_gap=args.hop_polish_gap,
        hop_cutoff=args.hop_cutoff, hop_share=args.hop_share, workers=args.workers,
        portfolio=args.portfolio, patterns=args.patterns, hop_relink=args.hop_relink,
        hop_focus=args.hop_focus, hop_inner=args.hop_inner, **extra)


@contextlib.contextmanager
def _progress(args, starts: int):
    """A tqdm bar on stderr of the starts and hops, with the incumbent; none with --quiet,
    and none when stderr is not a terminal (a log or a pipe)."""
    if args.quiet or not sys.stderr.isatty():
        yield
        return
    from tqdm import tqdm

    bar = tqdm(total=starts, unit="start", file=sys.stderr, dynamic_ncols=True,
               desc="design")
    hops = [0]

    def on(event: str, info: dict) -> None:
        if event == "hop":
            hops[0] += 1
            bar.set_postfix(hops=hops[0], lowest=f"{info['lowest']:.8g}")
        elif event == "start":
            bar.update(1)
            bar.set_postfix(hops=hops[0], best=f"{info['best']:.8g}")

    try:
        with listening(on):
            yield
    finally:
        bar.close()


def register(subparsers) -> None:
    p = subparsers.add_parser("design", help="design the pursuer minimising the mean meeting time")
    p.add_argument("--graph", default="grid:3x3")
    p.add_argument("--evader", default="rw",
                   help="rw, entropy, kemeny, stationary, tour, or a .npy/.csv chain")
    p.add_argument("--pi-p", default=None,
                   help="the pursuer's stationary distribution: 'uniform', 'evader' or a "
                        ".npy/.csv vector (default: evader, the paper's convention)")
    p.add_argument("--method", default="sqp", help=f"one of {available_methods()}")
    p.add_argument("--qp-solver", default=None,
                   help="QP backend of sqp/sqp-lbfgs (default: the measured fastest, daqp; "
                        "piqp for sqp-lbfgs)")
    p.add_argument("--starts", type=positive_int, default=1,
                   help="starting points; the best verified result is returned (default 1)")
    p.add_argument("--seed", type=int, default=0, help="seed of the starts and hops (default 0)")
    p.add_argument("--tol", type=positive_float, default=1e-8,
                   help="KKT tolerance of the local solves (default 1e-8)")
    p.add_argument("--time-limit", type=positive_seconds, default=None,
                   help="wall-clock seconds for the whole call (default: none)")
    p.add_argument("--x0", default=None,
                   help="first start: a chain from a .npy/.csv file (e.g. one --save wrote, "
                        "to continue a search), a chain model's name (rw, ...) or one "
                        "chain of the annuli or folded start library of a grid "
                        "(annuli:4-4-2, folded:4-4-2, folded-tongues:4-4-2), or "
                        "field:CHAIN, the start from that chain's direction field; made "
                        "feasible for pi_p first (Sinkhorn scaling) if it is not")
    p.add_argument("--hops", type=int, default=0,
                   help="basin-hopping steps after each start (solvers.hopping); with "
                        "--time-limit, e.g. --hops 1000000 --time-limit 60")
    p.add_argument("--hop-alpha", type=_alphas, default=0.8,
                   help="weight of the random chain in a hop (1: random restarts); "
                        "comma-separated weights run in stages, e.g. 1,0.3: restarts, "
                        "then hopping near the best of them")
    p.add_argument("--hop-patience", type=int, default=None,
                   help="end a start's hopping after this many hops without a new best")
    p.add_argument("--hop-radius", type=_radius, default=None,
                   help="ball move: redraw the flows within this graph distance of a "
                        "random node, --hop-alpha (e.g. 0.02) of a random chain elsewhere; "
                        "several, e.g. 4,2: each hop draws its radius from them (mixed)")
    p.add_argument("--hop-focus", type=_focus, default=0.0,
                   help="with --hop-radius: probability that a ball hop is centred on a "
                        "node the last improvement changed (focused centres), e.g. 0.5; "
                        "0: uniform centres")
    p.add_argument("--hop-inner", type=_inner, default=1.0,
                   help="with --hop-radius: the weight 0 < beta <= 1 of the random flows "
                        "within a ball hop's ball (partial redraws, e.g. 0.6); 1: redrawn")
    p.add_argument("--hop-intensify", type=_intensify, default=None,
                   help="ALPHA,PATIENCE[,RADIUS]: search around every new best minimum by "
                        "hops of weight ALPHA (ball hops of RADIUS) until PATIENCE in a row "
                        "fail, e.g. --hop-alpha 1 --hop-intensify 0.5,15 (restarts, each new "
                        "best polished); several joined by + run in turn until each fails, "
                        "e.g. 0.02,15,4+0.5,15")
    p.add_argument("--hop-polish-gap", type=_gap, default=0.0,
                   help="with --hop-intensify, polish also the minima within this relative "
                        "gap above the best so far (each once), e.g. 0.01")
    p.add_argument("--hop-cutoff", type=_cutoff, default=None,
                   help="DELTA,KAPPA: stop a hop's local solve (sqp) once its KKT residual "
                        "is <= KAPPA while its objective is above (1 + DELTA) times the "
                        "best so far, e.g. 0.01,1e-3 (restarts: safe up to 10x10, not at "
                        "20x20; 0,1e-3 for ball hops from a deep 20x20 minimum); "
                        "DELTA,KAPPA,polish: the solves of --hop-intensify's polishes only; "
                        "tiers joined by ';', e.g. '2e-4,1e-3;0,1e-5': cut at the first "
                        "iterate that any tier cuts; a trend tier DELTA,KAPPA,C, e.g. "
                        "0,inf,10: cut once the objective less C x its largest decrease of "
                        "the last 3 iterations is above (1 + DELTA) x the best so far "
                        "(measured: docs/search.md)")
    p.add_argument("--workers", type=positive_int, default=1,
                   help="run the starts (each with its own hopping) in this many processes "
                        "at once, e.g. --starts 2 --workers 2 --hops 1000000 --time-limit "
                        "240: two independent hopping runs on two cores")
    p.add_argument("--hop-share", nargs="?", const=True, default=False, choices=["merge"],
                   help="with --workers > 1: the workers' hopping runs share their best "
                        "minimum (a worker above it solves from it at its next hop): one "
                        "cooperative search, not reproducible from --seed; '--hop-share "
                        "merge': the worker then also relinks its own incumbent's patches "
                        "into that minimum (solvers.relink)")
    p.add_argument("--hop-relink", type=float, default=0.0, metavar="SHARE",
                   help="with --starts > 1: keep this share of --time-limit (0 <= SHARE < "
                        "1) for the end, when the best start's chain is relinked with the "
                        "others' patch by patch (solvers.relink: each patch where another "
                        "chain differs is moved into it and solved from there, a lower "
                        "minimum kept), e.g. 0.1")
    p.add_argument("--patterns", default=None, choices=sorted(PATTERNS),
                   help="structured starts (solvers.patterns): the starts after --x0 are "
                        "the library's first chains, and with hopping the others are the "
                        "first restarts; annuli: alternating annuli of circulation "
                        "(square grids only)")
    p.add_argument("--portfolio", type=_portfolio, default=None,
                   help="start i runs with the method options of entry i mod k of this "
                        "JSON list, e.g. --starts 2 --workers 2 --portfolio "
                        "'[{}, {\"curvature_backoff\": 1}]': SQP with and without the "
                        "curvature backoff at once")
    p.add_argument("--symmetry", default=None,
                   help="SQP on the subspace fixed by this symmetry class of F only "
                        "(names from --list-symmetries; meetingtime.symmetry)")
    p.add_argument("--list-symmetries", action="store_true",
                   help="print the symmetry classes of F for --graph/--evader and exit")
    p.add_argument("--save", default=None,
                   help="write P_p to a .npy or .csv file (exact; the suffix is checked "
                        "before the solve); --x0 and meetingtime evaluate read it back")
    p.add_argument("--eval-method", default="auto",
                   choices=["auto", "dense", "sparse", "krylov"],
                   help="meeting-time method for the evaluations")
    p.add_argument("--eval-rtol", default=None, type=_rtol,
                   help="relative residual of the iterative evaluations (default: "
                        "PursuerProblem.eval_rtol's; the result is verified at the core's)")
    p.add_argument("--blas-threads", default="auto", type=_threads,
                   help="'auto' (one thread up to n = 100), 'none' (library default) or N")
    p.add_argument("--json", action="store_true")
    p.add_argument("-q", "--quiet", action="store_true",
                   help="no progress bar (there is none when stderr is not a terminal)")
    p.set_defaults(func=_cmd)
