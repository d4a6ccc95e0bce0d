"""The isolated runner records hangs as timeouts and crashes as crashes; the sweep goes on."""

from __future__ import annotations

import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).parent))

import bench_helpers as h
from meetingtime.bench.isolate import run_isolated


def test_isolated_run_statuses():
    assert run_isolated(h.ok, 21, time_limit=60)["value"] == 42
    t = run_isolated(h.hang, time_limit=2)
    assert t["status"] == "timeout" and t["wall_seconds"] < 30
    c = run_isolated(h.crash, time_limit=30)
    assert c["status"] == "crash" and "exit code 3" in c["error"]
    e = run_isolated(h.boom, time_limit=30)
    assert e["status"] == "crash" and "MemoryError" in e["error"]
