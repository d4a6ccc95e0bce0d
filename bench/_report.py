"""Shared pieces of the benchmark reports: machine and commit stamps, CSV export."""

from __future__ import annotations

import csv
import os
import platform
import subprocess
from pathlib import Path

__all__ = ["commit", "machine", "write_csv"]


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
    try:
        return subprocess.run(["git", "rev-parse", "--short", "HEAD"], capture_output=True,
                              text=True, check=True).stdout.strip()
    except (OSError, subprocess.CalledProcessError):
        return "unknown"


def write_csv(rows: list[dict], path: Path, keys: list[str] | None = None) -> None:
    """All rows, one column per key seen (tracebacks left out)."""
    keys = keys or sorted({k for r in rows for k in r if k != "traceback"})
    with Path(path).open("w", newline="") as fh:
        w = csv.DictWriter(fh, fieldnames=keys, extrasaction="ignore")
        w.writeheader()
        w.writerows(rows)
