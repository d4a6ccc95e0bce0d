"""``meetingtime bound``: a lower bound (or a global certificate) for one instance.

The incumbent is the SQP multistart optimum (``--starts``), verified by the core; the bound
comes from :func:`relaxations.bounds.lower_bound` with ``--method``.
"""

from __future__ import annotations

import contextlib
import json
import sys

import numpy as np

from meetingtime.cliargs import nonnegative_int, positive_seconds
from meetingtime.progress import listening

from .api import design_pursuer
from .problems import build_problem


@contextlib.contextmanager
def _progress(args):
    """A tqdm line on stderr of the global solve's dual bound, incumbent and gap (SCIP
    reports them); none with --quiet or when stderr is not a terminal."""
    if args.quiet or not sys.stderr.isatty():
        yield
        return
    from tqdm import tqdm

    bar = tqdm(total=None, unit="node", file=sys.stderr, dynamic_ncols=True,
               desc=f"bound ({args.method})")

    def on(event: str, info: dict) -> None:
        if event == "bound":
            bar.n = int(info["nodes"])
            bar.set_postfix(dual=f"{info['dual']:.8g}", incumbent=f"{info['primal']:.8g}",
                            gap=f"{info['gap']:.2%}")

    try:
        with listening(on):
            yield
    finally:
        bar.close()


def _cmd(args) -> int:
    from meetingtime.relaxations.bounds import lower_bound

    prob = build_problem(args.graph, args.evader, args.pi_p)
    inc = None
    if args.starts > 0:
        inc = design_pursuer(prob, method="sqp", qp_solver="daqp", starts=args.starts,
                             seed=args.seed).P
    with _progress(args):
        res = lower_bound(prob, args.method, incumbent=inc, time_limit=args.time_limit)
    if args.json:
        out = res.summary()
        out["details"] = res.details
        out["P"] = None if res.P is None else np.asarray(res.P).tolist()
        print(json.dumps(out, default=float))
        return 0
    print(f"{prob.name}: n = {prob.n}, {prob.m} edge variables; method {res.method}")
    print(f"lower bound {res.lower_bound:.10g}   best pursuer (verified) "
          f"{res.upper_bound:.10g}   gap {res.gap:.2e}   "
          f"{'CERTIFIED (gap <= 1e-4)' if res.certified else 'not certified'}")
    print(f"status {res.status}; {res.seconds:.2f} s; "
          + ", ".join(f"{k} {v}" for k, v in res.details.items()))
    return 0


def register(subparsers) -> None:
    from meetingtime.relaxations.bounds import BOUND_METHODS

    p = subparsers.add_parser("bound", help="lower bound / global certificate for Problem 1")
    p.add_argument("--graph", default="ring:5")
    p.add_argument("--evader", default="rw")
    p.add_argument("--pi-p", default=None,
                   help="the pursuer's stationary distribution: 'uniform', 'evader' or a "
                        ".npy/.csv vector (default: evader, the paper's convention)")
    p.add_argument("--method", default="hunter", choices=list(BOUND_METHODS))
    p.add_argument("--time-limit", type=positive_seconds, default=600.0,
                   help="seconds for the bound method (default 600)")
    p.add_argument("--starts", type=nonnegative_int, default=4,
                   help="SQP starts for the incumbent (0: a cheap feasible pursuer)")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--json", action="store_true")
    p.add_argument("-q", "--quiet", action="store_true",
                   help="no progress line (there is none when stderr is not a terminal)")
    p.set_defaults(func=_cmd)
