"""``meetingtime bench ...`` subcommands (registered through the entry-point group)."""

from __future__ import annotations

from types import SimpleNamespace

from . import (
    basins,
    bounds,
    cutoff,
    design,
    fields,
    harness_cli,
    hessian,
    hopping,
    linsolve,
    multilevel,
    qp_replay,
    relaxations,
    relink,
    symmetry,
    workers,
)

# name -> (module with add_arguments and _run, help)
COMMANDS = {
    "run": (SimpleNamespace(add_arguments=harness_cli.add_run_arguments, _run=harness_cli._run),
            "run a suite (paper, scaling, linsolve, qp, or yours) into the results store"),
    "report": (SimpleNamespace(add_arguments=harness_cli.add_report_arguments,
                               _run=harness_cli._report),
               "write the Markdown report, CSV export and profiles of stored runs"),
    "bounds": (bounds, "lower bounds and global certificates (relaxations.bounds) into the store"),
    "linsolve": (linsolve, "meeting-time evaluation methods across sizes"),
    "relaxations": (relaxations, "convex special cases: methods and solvers"),
    "design": (design, "our SQP against the peers on grids"),
    "basins": (basins, "local minima over many starts; expected time to the best known"),
    "hopping": (hopping, "basin hopping against random restarts, ERT under a time budget"),
    "qp": (qp_replay, "the SQP's QP subproblems replayed across backends"),
    "hessian": (hessian, "the exact Hessian: structured contraction vs m solves"),
    "symmetry": (symmetry, "local solves from symmetric starts and in fixed subspaces"),
    "multilevel": (multilevel, "coarse-to-fine starts on grids against random starts"),
    "cutoff": (cutoff, "the end game of a local SQP solve and the hopping's cutoff rule"),
    "relink": (relink, "the patches where local minima differ, each moved into the best"),
    "fields": (fields, "direction fields of chains as cycles; against a start library"),
    "workers": (workers, "design_pursuer(workers=2) against one run and two side by side"),
}


def register(subparsers) -> None:
    p = subparsers.add_parser("bench", help="benchmarks: " + ", ".join(COMMANDS))
    sub = p.add_subparsers(dest="bench_command", required=True)
    for name, (mod, text) in COMMANDS.items():
        q = sub.add_parser(name, help=text)
        mod.add_arguments(q)
        q.set_defaults(func=mod._run)
