"""Shared pieces of the benchmark reports: machine and commit stamps, CSV export."""

from __future__ import annotations

import csv
import os
import platform
import shlex
import subprocess
import sys
from pathlib import Path

from meetingtime.cliargs import positive_int, positive_seconds

__all__ = ["add_report_arguments", "best_known_values", "budgets_by_side", "commit",
           "invocation", "machine", "missing_csv", "positive_int", "positive_seconds",
           "read_start_rows", "run_sweep", "start_rows", "start_sweep_arguments", "write_csv"]


def invocation(name: str) -> str | None:
    """The command line of ``meetingtime bench NAME ...`` for a report's header (None when
    called otherwise, e.g. from a test), shell-quoted so that it can be pasted back
    (``--plan 'a|b'``)."""
    if sys.argv[1:3] != ["bench", name]:
        return None
    return f"meetingtime bench {name} " + shlex.join(sys.argv[3:])


def missing_csv(name: str, *paths) -> bool:
    """Print the usage error for the first given CSV path that is not a file; True if any."""
    for path in paths:
        if path and not Path(path).is_file():
            print(f"meetingtime bench {name}: error: no such CSV file: {path}", file=sys.stderr)
            return True
    return False


def best_known_values(text: str) -> dict[str, float]:
    """``--best`` values, ``"8x8=73.926,10x10=116.0"`` -> ``{"8x8": 73.926, ...}`` (an
    argparse ``type``: a malformed item is a clear usage error, not a traceback)."""
    import argparse

    out = {}
    for item in filter(None, (s.strip() for s in text.split(","))):
        grid, sep, value = item.partition("=")
        try:
            if not sep or not grid.strip():
                raise ValueError
            out[grid.strip()] = float(value)
        except ValueError:
            raise argparse.ArgumentTypeError(
                f"{item!r} is not GRID=VALUE (e.g. '10x10=116.0028')") from None
    return out


def budgets_by_side(text: str) -> dict:
    """An argparse ``type`` for ``--budget``: seconds by grid side, ``"8=40,10=90"`` ->
    ``{8: 40.0, 10: 90.0}`` (a side may be written ``10x10``)."""
    import argparse

    try:
        out = {int(k.split("x")[0]): float(v)
               for k, v in (p.split("=") for p in text.split(",") if p)}
    except ValueError:
        out = {}
    if not out or min(out.values()) <= 0:
        raise argparse.ArgumentTypeError(
            f"budgets look like '8=40,10=90' (positive seconds), not {text!r}")
    return out


def add_report_arguments(p, name: str) -> None:
    """The options every sweep with a CSV of its own shares: ``--best`` (best known values
    from elsewhere), ``--from-csv`` (rewrite the report of a ``NAME.csv`` without running
    anything) and ``-q``."""
    p.add_argument("--best", type=best_known_values, default={},
                   help="best known values from elsewhere, e.g. '10x10=116.0028'")
    p.add_argument("--from-csv", default=None,
                   help=f"write the report of a {name}.csv without running anything")
    p.add_argument("-q", "--quiet", action="store_true")


def grid_sides(text: str) -> tuple[int, ...]:
    """An argparse ``type`` for ``--sides``: comma-separated grid sides, each >= 2."""
    import argparse

    try:
        sides = tuple(int(t) for t in text.split(","))
    except ValueError:
        sides = ()
    if not sides or min(sides) < 2:
        raise argparse.ArgumentTypeError(f"expected grid sides like '6,8,10', not {text!r}")
    return sides


def machine() -> str:
    """CPU model, core count and Python version (what every report header states)."""
    cpu = platform.processor() or platform.machine()
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                cpu = line.split(":", 1)[1].strip()
                break
    except OSError:
        pass
    return f"{cpu}, {os.cpu_count()} cores, Python {platform.python_version()}"


def commit() -> str:
    """The git commit of the code that runs: asked of the package's own folder, not of the
    working directory (a run from elsewhere names this code, not another repository);
    ``meetingtime X.Y.Z`` where the package is not a git checkout (an installed wheel)."""
    import meetingtime

    here = Path(meetingtime.__file__).resolve().parent
    try:
        return subprocess.run(["git", "rev-parse", "--short", "HEAD"], capture_output=True,
                              text=True, check=True, cwd=here).stdout.strip()
    except (OSError, subprocess.CalledProcessError):
        return f"meetingtime {meetingtime.__version__}"


def write_csv(rows: list[dict], path: Path, keys: list[str] | None = None) -> None:
    """All rows, one column per key seen (tracebacks left out)."""
    keys = keys or sorted({k for r in rows for k in r if k != "traceback"})
    with Path(path).open("w", newline="") as fh:
        w = csv.DictWriter(fh, fieldnames=keys, extrasaction="ignore")
        w.writeheader()
        w.writerows(rows)


def run_row(fn, *args, key: dict, time_limit: float, context, rows: list,
            checkpoint: Path | None = None, csv_keys: list[str] | None = None) -> dict:
    """One isolated run (:func:`bench.isolate.run_isolated`) as a results row: ``key`` and
    ``fn``'s dict; a timeout or crash keeps its wall time as ``seconds``.  The row is
    appended to ``rows`` and, with ``checkpoint``, all rows so far are rewritten to that CSV
    (nothing is lost if a sweep is stopped)."""
    from .isolate import run_isolated

    row = {**key, **run_isolated(fn, *args, time_limit=time_limit, context=context)}
    if row["status"] != "ok":
        row["seconds"] = row["wall_seconds"]
    rows.append(row)
    if checkpoint is not None:
        write_csv(rows, checkpoint, keys=csv_keys)
    return row


def start_rows(row: dict, key: dict) -> list[dict]:
    """The rows of one isolated job that ran several starts (``row["starts"]``, one dict
    per start): each start's row is ``key``, the job's status and wall time, and the start's
    values; a job that timed out or crashed is one row with its status and error."""
    if row["status"] == "ok":
        return [{**key, "status": "ok", "wall_seconds": row["wall_seconds"], **s}
                for s in row["starts"]]
    return [{**key, "status": row["status"], "error": row.get("error", ""),
             "wall_seconds": row["wall_seconds"], "index": ""}]


def read_start_rows(path, numeric) -> list[dict]:
    """Rows written from :func:`start_rows` back from their CSV: the ``numeric`` columns
    as floats (``nan`` for an empty cell), ``feasible`` a bool, ``index`` an int (``""``
    for a failed job's row) and ``iterations`` an int."""
    import math

    rows = []
    with open(path, newline="") as f:
        for r in csv.DictReader(f):
            for k in numeric:
                r[k] = float(r[k]) if r.get(k) not in (None, "") else math.nan
            r["feasible"] = r.get("feasible") == "True"
            r["index"] = int(r["index"]) if r.get("index") not in (None, "") else ""
            r["iterations"] = int(r["iterations"]) if r.get("iterations") else 0
            rows.append(r)
    return rows


def run_sweep(args, name: str, run, write, load) -> int:
    """``meetingtime bench NAME``'s body for a sweep with a CSV of its own: ``--from-csv``
    rows (``load(path)``) or a fresh run (``run(checkpoint)``, its rows checkpointed to
    ``NAME.partial.csv`` in ``--out``), then ``write(rows, command)`` (``NAME.md`` in
    ``--out``).  2 (a usage error) for a ``--from-csv`` path that is not a file."""
    cmd = invocation(name)
    if missing_csv(name, args.from_csv):
        return 2
    args.out.mkdir(parents=True, exist_ok=True)
    rows = load(args.from_csv) if args.from_csv else run(args.out / f"{name}.partial.csv")
    write(rows, cmd)
    print(f"report: {args.out / (name + '.md')}")
    return 0


def start_sweep_arguments(p, name: str, starts: int, sides: tuple[int, ...],
                          sides_type=None) -> None:
    """The options of a sweep over grid sides with several starts per job (symmetry,
    multilevel, cutoff): ``--out``, ``--starts``, ``--sides`` (parsed by ``sides_type``,
    :func:`grid_sides` by default), ``--workers`` and :func:`add_report_arguments`."""
    p.add_argument("--out", type=Path, default=Path("bench/results"))
    p.add_argument("--starts", type=positive_int, default=starts)
    p.add_argument("--sides", type=sides_type or grid_sides, default=sides)
    p.add_argument("--workers", type=positive_int, default=1)
    add_report_arguments(p, name)
