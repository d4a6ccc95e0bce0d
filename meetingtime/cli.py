"""The ``meetingtime`` command line.

Subcommands are discovered through the ``meetingtime.commands`` entry-point group, so the
core never imports ``solvers/`` or ``bench/``: each package declares its own commands
in ``pyproject.toml``.  Chain models (``--pursuer``/``--evader``) are looked up the same
way in the ``meetingtime.models`` group; the core provides ``rw`` and ``identity``.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import sys
import time
from importlib.metadata import entry_points

import numpy as np

from . import __version__
from .chains import check_distribution, stationary_distribution
from .errors import MeetingTimeError
from .graphs import parse_graph
from .io import DISTRIBUTION_SPECS, load_distribution, load_model
from .meeting import solve_meeting_times

__all__ = ["build_parser", "main"]


def _distribution(spec: str | None, P: np.ndarray, name: str, evader_pi=None) -> np.ndarray:
    """``--pi-p``/``--pi-e`` (:func:`meetingtime.io.load_distribution`), checked stationary
    for its chain; default the chain's own stationary distribution."""
    if spec is None:
        return stationary_distribution(P)
    v = load_distribution(spec, P.shape[0], evader_pi=evader_pi, name=f"--{name.replace('_', '-')}")
    return check_distribution(v, P, name=name)


def _cmd_evaluate(args: argparse.Namespace) -> int:
    A = parse_graph(args.graph)
    P_p, P_e = load_model(args.pursuer, A), load_model(args.evader, A)
    pi_e = _distribution(args.pi_e, P_e, "pi_e")
    pi_p = _distribution(args.pi_p, P_p, "pi_p", evader_pi=pi_e)
    t = time.perf_counter()
    res = solve_meeting_times(P_p, P_e, method=args.method)
    seconds = time.perf_counter() - t
    M = res.M
    W = np.outer(pi_p, pi_e)
    F = float(np.sum(W[W > 0] * M[W > 0]))
    never = np.argwhere(~res.finite)
    fin = M[res.finite]
    out = {
        "graph": args.graph,
        "n": int(A.shape[0]),
        "pursuer": args.pursuer,
        "evader": args.evader,
        "method": res.method,
        "mean_meeting_time": F if math.isfinite(F) else None,
        "mean_meeting_time_is_infinite": not math.isfinite(F),
        "M_min": float(fin.min()) if fin.size else None,
        "M_max": float(fin.max()) if fin.size else None,
        "never_meet_pairs": len(never),
        "never_meet_examples": never[:10].tolist(),
        "residual": res.residual,
        "seconds": seconds,
    }
    if args.full:
        out["M"] = np.where(res.finite, M, np.nan).tolist()
    if args.json:
        print(json.dumps(out, allow_nan=True))
        return 0
    print(f"graph {args.graph} (n = {out['n']}), pursuer {args.pursuer}, evader {args.evader}")
    print(f"method {res.method}: {seconds:.3f} s, relative residual {res.residual:.1e}")
    print(f"mean meeting time  pi_p^T M pi_e = {F:.10g}")
    if fin.size:
        print(f"M over finite pairs: min {fin.min():.6g}, max {fin.max():.6g}")
    if len(never):
        ex = ", ".join(f"({i}, {j})" for i, j in never[:10])
        print(f"{len(never)} pairs never meet (M = inf), e.g. {ex}")
    else:
        print("every pair meets almost surely")
    if args.full:
        with np.printoptions(precision=4, suppress=True, linewidth=120):
            print(M)
    return 0


def register_evaluate(subparsers) -> None:
    p = subparsers.add_parser(
        "evaluate", help="meeting times of a pursuer/evader pair on a graph",
        description="Compute the meeting-time matrix M (Theorem 1) and the mean meeting time.",
    )
    p.add_argument("--graph", default="ring:5",
                   help="ring:N, complete:N, grid:RxC, rgg:N[:R[:SEED]], er:N:P[:SEED] or a file")
    p.add_argument("--pursuer", default="rw", help="model name or .npy/.csv matrix (default rw)")
    p.add_argument("--evader", default="rw", help="model name or .npy/.csv matrix (default rw)")
    p.add_argument("--pi-p", default=None,
                   help=f"{DISTRIBUTION_SPECS}, stationary for the pursuer (default: its own)")
    p.add_argument("--pi-e", default=None,
                   help=f"{DISTRIBUTION_SPECS}, stationary for the evader (default: its own)")
    p.add_argument("--method", default="auto", help="auto, dense, sparse or krylov")
    p.add_argument("--full", action="store_true", help="print the whole matrix M")
    p.add_argument("--json", action="store_true", help="machine-readable output")
    p.set_defaults(func=_cmd_evaluate)


# help of the options the subcommands share, where a subcommand gives none
SHARED_HELP = {
    "--graph": "graph spec: ring:N, complete:N, grid:RxC, rgg:N[:R[:SEED]], er:N:P[:SEED], "
               "map:IMAGE[:8] or a file",
    "--evader": "evader model (rw, entropy, kemeny, stationary, tour) or a .npy/.csv chain",
    "--method": "method name",
    "--methods": "comma-separated method names",
    "--qp-solver": "QP backend",
    "--tol": "KKT tolerance of the local solves",
    "--seed": "seed of the starts",
    "--starts": "starting points per instance",
    "--runs": "replicates per configuration",
    "--sides": "grid sides, comma-separated",
    "--workers": "processes at once",
    "--time-limit": "seconds per run",
    "--instances": "comma-separated instance names or specs",
    "--suite": "a built-in suite, a module with SUITE, or a .json/.yaml file",
    "--results": "folder of the results store",
    "--rerun": "redo runs already stored",
    "--executor": "where runs execute: local processes or a Dask cluster",
    "--no-report": "do not write the report after the sweep",
    "--shift": "shift (seconds) of the shifted geometric mean; default the harness's",
    "--out": "output folder",
    "--json": "machine-readable output",
    "--quiet": "no progress output",
}


class _HelpFormatter(argparse.ArgumentDefaultsHelpFormatter):
    """Every option's default shown, unless its help states it already."""

    def _get_help_string(self, action):
        text = action.help or ""
        if "default" in text.lower() or action.default in (None, False, argparse.SUPPRESS):
            return text
        return super()._get_help_string(action)


def _finish(parser: argparse.ArgumentParser) -> None:
    """Shared help where a subcommand gave none, and defaults shown, in every parser."""
    parser.formatter_class = _HelpFormatter
    for action in parser._actions:
        if isinstance(action, argparse._SubParsersAction):
            for sub in action.choices.values():
                _finish(sub)
        elif action.option_strings and not action.help:
            action.help = SHARED_HELP.get(action.option_strings[-1])


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="meetingtime", description="Meeting times of random walks for robotic surveillance."
    )
    parser.add_argument("--version", action="version", version=f"meetingtime {__version__}")
    sub = parser.add_subparsers(dest="command", required=True)
    register_evaluate(sub)
    for ep in sorted(entry_points(group="meetingtime.commands"), key=lambda e: e.name):
        if ep.name != "evaluate":
            ep.load()(sub)
    _finish(parser)
    return parser


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    try:
        return int(args.func(args) or 0)
    except MeetingTimeError as exc:
        print(f"meetingtime: error: {exc}", file=sys.stderr)
        return 2
    except BrokenPipeError:
        # the reader went away (``meetingtime ... | head``): end quietly, as the Python
        # docs advise, with stdout pointed at devnull so the interpreter's flush is silent
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, sys.stdout.fileno())
        return 1


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
