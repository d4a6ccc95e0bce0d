"""``meetingtime bench ...`` subcommands (registered through the entry-point group)."""

from __future__ import annotations

from . import design, linsolve, qp_replay, relaxations


def register(subparsers) -> None:
    p = subparsers.add_parser("bench", help="benchmarks: linsolve, ...")
    sub = p.add_subparsers(dest="bench_command", required=True)
    q = sub.add_parser("linsolve", help="meeting-time evaluation methods across sizes")
    linsolve.add_arguments(q)
    q.set_defaults(func=linsolve._run)
    r = sub.add_parser("relaxations", help="convex special cases: methods and solvers")
    relaxations.add_arguments(r)
    r.set_defaults(func=relaxations._run)
    d = sub.add_parser("design", help="our SQP against the peers on grids")
    design.add_arguments(d)
    d.set_defaults(func=design._run)
    q2 = sub.add_parser("qp", help="the SQP's QP subproblems replayed across backends")
    qp_replay.add_arguments(q2)
    q2.set_defaults(func=qp_replay._run)
