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


def _gone(pid: int) -> bool:
    """The process has ended (or is a zombie waiting for a reaper)."""
    try:
        with open(f"/proc/{pid}/status") as f:
            return any(line.startswith("State:") and "Z" in line for line in f)
    except FileNotFoundError:
        return True


def test_a_timed_out_run_takes_the_processes_it_started_with_it(tmp_path):
    import time

    pid_file = tmp_path / "helper.pid"
    for context in ("spawn", "forkserver"):
        out = run_isolated(h.hang_with_a_helper, str(pid_file), time_limit=3, context=context)
        assert out["status"] == "timeout"
        pid = int(pid_file.read_text())
        for _ in range(50):
            if _gone(pid):
                break
            time.sleep(0.1)
        assert _gone(pid), f"the run's helper {pid} survived its timeout ({context})"


def test_provenance_names_this_code_wherever_it_runs(tmp_path, monkeypatch):
    import subprocess

    from meetingtime.bench._report import commit

    import meetingtime

    here = subprocess.run(["git", "rev-parse", "--short", "HEAD"], capture_output=True,
                          text=True, cwd=h.__file__.rsplit("/", 2)[0])
    other = tmp_path / "other"
    other.mkdir()
    for cmd in (["git", "init", "-q"], ["git", "-c", "user.name=x", "-c", "user.email=x@y",
                                        "commit", "-q", "--allow-empty", "-m", "x"]):
        subprocess.run(cmd, cwd=other, check=True)
    monkeypatch.chdir(other)  # a run from inside another repository
    if here.returncode == 0:
        assert commit() == here.stdout.strip()
    fake = tmp_path / "site" / "meetingtime"
    fake.mkdir(parents=True)
    monkeypatch.setattr(meetingtime, "__file__", str(fake / "__init__.py"))
    assert commit() == f"meetingtime {meetingtime.__version__}"  # an installed wheel
