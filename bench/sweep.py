"""``bench run``: a sweep of (instance, method, settings, seed) runs into the store.

Runs already in the store are skipped (resume), unless ``rerun`` (all) or ``rerun_failed``
(those that timed out, crashed, were not found or not verified feasible). Every finished run
is written at once, in its own transaction, by this process alone.
"""

from __future__ import annotations

import itertools
import sys
import uuid
from dataclasses import dataclass, field
from pathlib import Path

from .environment import machine_info, versions
from .settings import get_settings, native_options
from .store import ResultStore
from .suites import Suite, SuiteError

__all__ = ["SweepSummary", "plan_tasks", "run_sweep"]


@dataclass
class SweepSummary:
    planned: int = 0
    skipped: int = 0
    done: int = 0
    failed: int = 0
    statuses: dict = field(default_factory=dict)
    store: Path | None = None


def _method_check(suite: Suite, methods: list[str]) -> None:
    if suite.kind != "design":
        return
    from meetingtime.solvers import available_methods
    from meetingtime.solvers.qp import available_backends

    avail, qps = set(available_methods()), set(available_backends())
    for m in methods:
        if ":" in m:
            continue
        meth, _, qp = m.partition("/")
        if meth not in avail:
            raise SuiteError(f"method {m!r} is not available here; available: "
                             f"{sorted(avail)}")
        if qp and qp not in qps:
            raise SuiteError(f"QP backend {qp!r} of {m!r} is not installed; installed: "
                             f"{sorted(qps)}")


def plan_tasks(suite: Suite, methods, settings, seeds, time_limit: float) -> list[dict]:
    """Every task of the sweep (plain dicts, picklable for any executor)."""
    methods = list(methods or suite.methods)
    _method_check(suite, methods)
    tasks = []
    for inst, m, s, seed in itertools.product(suite.instances, methods, settings, seeds):
        st = get_settings(s)
        meth, _, qp = m.partition("/")
        native = {} if ":" in m or suite.kind != "design" else native_options(meth, qp, st)
        if suite.kind == "qp":
            native = native_options("", m, st)
        tasks.append({"suite": suite.name, "kind": suite.kind, "instance": inst.to_dict(),
                      "method": m, "settings": st.to_dict(), "seed": int(seed),
                      "time_limit": float(time_limit), "native": native})
    return tasks


def _row(result: dict, executor: str) -> dict:
    row = dict(result)
    inst, st = row.pop("instance"), row.pop("settings")
    row.update(instance=inst["name"], instance_json=inst, settings=st["name"],
               settings_json=st, native_json=row.pop("native", {}),
               residuals_json=row.pop("residuals", None), trace_json=row.pop("trace", None),
               versions_json=versions(), machine_json=machine_info(),
               commit_id=machine_info()["commit"], executor=executor)
    if row.get("status") == "ok" and row.get("error"):
        row["status"] = "error"
    extra = {k: row.pop(k) for k in ("traceback", "verify_message", "qps", "median_qp_ms",
                                     "warnings", "output", "survivors", "modules") if k in row}
    row["extra_json"] = extra or None
    return row


def run_sweep(suite: Suite, results: str | Path, *, methods=None, settings=("default",),
              seeds=(0,), time_limit: float = 60.0, executor=None, rerun: bool = False,
              rerun_failed: bool = False, progress: bool = True) -> SweepSummary:
    """Run the sweep and store every finished run; returns counts (see module docstring)."""
    from .executors import LocalExecutor

    tasks = plan_tasks(suite, methods, settings, seeds, time_limit)
    summary = SweepSummary(planned=len(tasks))
    store = ResultStore(results)
    summary.store = store.path
    stored = store.keys(suite.name)

    def todo(t):
        k = (t["instance"]["name"], t["method"], t["settings"]["name"], t["seed"])
        if k not in stored or rerun:
            return True
        return rerun_failed and not stored[k][1]

    pending = [t for t in tasks if todo(t)]
    summary.skipped = len(tasks) - len(pending)
    executor = executor or LocalExecutor(1)
    bar = None
    if progress and pending:
        from tqdm import tqdm

        bar = tqdm(total=len(pending), unit="run", file=sys.stderr, dynamic_ncols=True,
                   desc=f"{suite.name} ({summary.skipped} stored)")
    owner = uuid.uuid4().hex
    seen = store.ids(suite.name)  # the rows as planned: one replaced since is another's

    def claimed(tasks):  # claimed one by one, as the executor takes them
        for t in tasks:
            k = (t["instance"]["name"], t["method"], t["settings"]["name"], t["seed"])
            if store.claim((suite.name, *k), owner, seen.get(k)):
                yield t
            else:
                summary.skipped += 1
                if bar is not None:
                    bar.update(1)

    try:
        for res in executor.map(claimed(pending)):
            row = _row(res, executor.name)
            store.put(row)
            summary.done += 1
            summary.statuses[row["status"]] = summary.statuses.get(row["status"], 0) + 1
            bad = row["status"] != "ok" or not row.get("found") or not row.get("feasible")
            summary.failed += bad
            if bar is not None:
                bar.set_postfix(failed=summary.failed, last=f"{row['instance']} {row['method']}",
                                refresh=False)
                bar.update(1)
    finally:
        if bar is not None:
            bar.close()
        store.release(owner)
        store.close()
    return summary
