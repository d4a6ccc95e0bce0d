"""``meetingtime bench run`` and ``meetingtime bench report``."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from meetingtime.cliargs import int_list, positive_int, positive_seconds

from .settings import PRESETS

DEFAULT_RESULTS = Path("bench/results")


def add_run_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--suite", default="paper",
                   help="paper (default), scaling, linsolve, qp, a module with SUITE, or a "
                        ".json/.yaml file")
    p.add_argument("--results", type=Path, default=DEFAULT_RESULTS,
                   help="directory of the store (results.sqlite) and reports")
    p.add_argument("--methods", default=None,
                   help="comma-separated methods (default: the suite's), e.g. sqp/daqp,slsqp")
    p.add_argument("--instances", default=None, help="comma-separated subset of instances")
    p.add_argument("--settings", default="default",
                   help=f"comma-separated presets or 'all' ({', '.join(PRESETS)})")
    p.add_argument("--seeds", type=int_list, default=(0,),
                   help="comma-separated seeds of the common start (default 0)")
    p.add_argument("--time-limit", type=positive_seconds, default=60.0, help="seconds per run")
    p.add_argument("--executor", choices=("local", "dask"), default="local")
    p.add_argument("--jobs", type=positive_int, default=1,
                   help="local executor: runs at a time (default 1)")
    p.add_argument("--scheduler", default=None, help="dask: scheduler address")
    p.add_argument("--dask-local", type=int, default=None, metavar="N",
                   help="dask: start a LocalCluster of N workers")
    p.add_argument("--rerun", action="store_true", help="redo runs already stored")
    p.add_argument("--rerun-failed", action="store_true",
                   help="redo stored runs that failed (timeout, crash, not found/feasible)")
    p.add_argument("--no-report", action="store_true")
    p.add_argument("--shift", type=float, default=None, help="shifted geometric mean shift (s)")
    p.add_argument("-q", "--quiet", action="store_true", help="no progress bar")


def _run(args) -> int:
    from .executors import DaskExecutor, LocalExecutor
    from .report import write_report
    from .suites import load_suite
    from .sweep import run_sweep

    suite = load_suite(args.suite)
    if args.instances:
        suite = suite.select(args.instances.split(","))
    settings = list(PRESETS) if args.settings == "all" else args.settings.split(",")
    if args.executor == "dask" or args.scheduler or args.dask_local:
        ex = DaskExecutor(args.scheduler, args.dask_local or 2)
    else:
        ex = LocalExecutor(args.jobs)
    try:
        s = run_sweep(suite, args.results, methods=args.methods.split(",") if args.methods
                      else None, settings=settings,
                      seeds=list(args.seeds),
                      time_limit=args.time_limit, executor=ex, rerun=args.rerun,
                      rerun_failed=args.rerun_failed, progress=not args.quiet)
    finally:
        ex.close()
    print(f"{suite.name}: {s.planned} runs planned, {s.skipped} already stored, {s.done} run "
          f"({', '.join(f'{k} {v}' for k, v in sorted(s.statuses.items())) or 'none'}); "
          f"store: {s.store}")
    if not args.no_report:
        kw = {} if args.shift is None else {"shift": args.shift}
        path = write_report(args.results, suite.name, **kw)
        print(f"report: {path}")
    return 0


def add_report_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--results", type=Path, default=DEFAULT_RESULTS)
    p.add_argument("--suite", default=None, help="default: every suite in the store")
    p.add_argument("--out", type=Path, default=None, help="default: RESULTS/SUITE/")
    p.add_argument("--shift", type=float, default=None)


def _report(args) -> int:
    from .report import write_report
    from .store import StoreError, load_results

    suites = [args.suite] if args.suite else sorted(
        set(load_results(args.results)["suite"]) |
        set(load_results(args.results, bounds=True)["suite"]))
    kw = {} if args.shift is None else {"shift": args.shift}
    if args.suite:
        print(f"report: {write_report(args.results, args.suite, args.out, **kw)}")
        return 0
    for s in suites:  # every suite: one that cannot be reported here is said, not fatal
        try:
            print(f"report: {write_report(args.results, s, args.out, **kw)}")
        except StoreError as exc:
            print(f"meetingtime: note: suite {s!r} not reported: {exc}", file=sys.stderr)
    return 0
