"""The results store: one SQLite file (stdlib ``sqlite3``, WAL mode), one row per run.

Every finished run is committed in its own transaction as soon as it arrives, with
``synchronous=FULL``: a sweep killed at any point (even ``kill -9``) loses only the runs
that had not finished, and ``bench run`` again skips what is stored. A run is keyed by
``(suite, instance, method, settings, seed)``; rerunning a key replaces its row.  A sweep
claims each run before it starts (the ``claims`` table), so two sweeps on one store share
the work instead of both doing all of it.

Rows are plain data: scalar columns for what the report aggregates, JSON columns for the
rest (instance, settings and each solver's native options, residuals, the objective trace,
package versions, machine), and the pursuer chain as a compressed ``.npy`` blob so that a
report can re-verify it later.

The store is not committed; its exports are (:func:`export_suite`). A new store created
beside exports starts with their known optima and bounds, so that the first run of a suite
in a fresh clone does not lose them.
"""

from __future__ import annotations

import json
import os
import socket
import sqlite3
from datetime import UTC, datetime
from pathlib import Path

import numpy as np

from meetingtime import MeetingTimeError

__all__ = ["STORE_NAME", "ResultStore", "StoreError", "export_suite", "load_results"]

STORE_NAME = "results.sqlite"


class StoreError(MeetingTimeError):
    """A results store that cannot be created, opened or written (named in the message)."""

SCALARS = {
    "suite": "TEXT", "kind": "TEXT", "instance": "TEXT", "method": "TEXT",
    "settings": "TEXT", "seed": "INTEGER", "status": "TEXT", "found": "INTEGER",
    "feasible": "INTEGER", "objective": "REAL", "claimed_objective": "REAL", "f0": "REAL",
    "max_residual": "REAL", "kkt": "REAL", "solver_status": "TEXT", "message": "TEXT",
    "error": "TEXT", "wall_seconds": "REAL", "solve_seconds": "REAL", "build_seconds": "REAL",
    "eval_seconds": "REAL", "qp_seconds": "REAL", "overhead_seconds": "REAL",
    "iterations": "INTEGER", "nfev": "INTEGER", "ngev": "INTEGER", "nhev": "INTEGER",
    "qp_solves": "INTEGER", "qp_failures": "INTEGER", "n": "INTEGER", "m": "INTEGER",
    "peak_mib": "REAL", "time_limit": "REAL", "commit_id": "TEXT", "executor": "TEXT",
    "finished": "TEXT",
}
JSONS = ("instance_json", "settings_json", "native_json", "residuals_json", "trace_json",
         "versions_json", "machine_json", "extra_json")
KEY = ("suite", "instance", "method", "settings", "seed")


def _alive(pid: int, host: str) -> bool:
    """Whether the process that holds a claim is running (a claim from another host is
    taken to be live: its process cannot be checked from here)."""
    if host != socket.gethostname():
        return True
    try:
        os.kill(int(pid), 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True
    return True


def _jsonable(v):
    if isinstance(v, float | np.floating):
        return float(v)  # json writes Infinity/NaN, which json.loads reads back
    if isinstance(v, np.integer | np.bool_):
        return v.item()
    if isinstance(v, dict):
        return {str(k): _jsonable(x) for k, x in v.items()}
    if isinstance(v, list | tuple):
        return [_jsonable(x) for x in v]
    return v


class ResultStore:
    """Append-and-replace store of benchmark runs (see the module docstring)."""

    def __init__(self, path: str | Path):
        path = Path(path)
        if path.is_dir() or not path.suffix:
            path = path / STORE_NAME
        try:
            path.parent.mkdir(parents=True, exist_ok=True)
        except OSError as exc:
            raise StoreError(f"cannot create the results folder {str(path.parent)!r}: "
                             f"{exc.strerror}") from None
        self.path = path
        new = not path.exists()
        try:
            self._open(path)
        except sqlite3.DatabaseError as exc:  # never overwritten: reported as it is
            raise StoreError(f"results store {str(path)!r} cannot be used: {exc} (a corrupt "
                             "file is left as it is; move it away or give another --results)"
                             ) from None
        if new:
            self._seed(path.parent)

    def _seed(self, folder: Path) -> None:
        """Start a new store with the known optima and bounds of the exports beside it.

        Bounds are facts about instances, not about runs (``bench bounds`` computes them
        apart, in hours where SCIP runs), and a fresh clone carries them only in its
        exports. Without them, the first ``bench run`` of a suite in a fresh clone would
        write a report and exports without its bounds, and lose the committed ones.
        """
        if not _exports(folder):
            return
        for table, cols in (("known", _KNOWN_COLUMNS), ("bounds", _BOUND_COLUMNS)):
            df = _load_exports(folder, suite=None, known=table == "known",
                               bounds=table == "bounds")
            if df.empty:
                continue
            df = df.reindex(columns=cols)
            rows = [[None if isinstance(v, float) and np.isnan(v) else
                     v.item() if isinstance(v, np.generic) else v for v in r]
                    for r in df.itertuples(index=False)]
            with self._con:
                self._con.execute("BEGIN IMMEDIATE")
                self._con.executemany(f"INSERT OR IGNORE INTO {table} ({', '.join(cols)}) "
                                      f"VALUES ({', '.join('?' * len(cols))})", rows)

    def _open(self, path: Path) -> None:
        self._con = sqlite3.connect(path, timeout=60, isolation_level=None)
        self._con.execute("PRAGMA journal_mode=WAL")
        self._con.execute("PRAGMA synchronous=FULL")
        cols = ", ".join(f"{k} {t}" for k, t in SCALARS.items())
        jcols = ", ".join(f"{k} TEXT" for k in JSONS)
        self._con.execute(f"CREATE TABLE IF NOT EXISTS runs (id INTEGER PRIMARY KEY, {cols}, "
                          f"{jcols}, P BLOB, UNIQUE({', '.join(KEY)}))")
        self._con.execute("CREATE TABLE IF NOT EXISTS bounds (suite TEXT, instance TEXT, "
                          "method TEXT, status TEXT, lower_bound REAL, upper_bound REAL, "
                          "gap REAL, certified INTEGER, seconds REAL, details_json TEXT, "
                          "commit_id TEXT, finished TEXT, PRIMARY KEY (suite, instance, method))")
        self._con.execute("CREATE TABLE IF NOT EXISTS claims (suite TEXT, instance TEXT, "
                          "method TEXT, settings TEXT, seed INTEGER, owner TEXT, pid INTEGER, "
                          "host TEXT, claimed TEXT, PRIMARY KEY (suite, instance, method, "
                          "settings, seed))")
        self._con.execute("CREATE TABLE IF NOT EXISTS known (suite TEXT, instance TEXT, "
                          "lower_bound REAL, upper_bound REAL, certified INTEGER, "
                          "source TEXT, PRIMARY KEY (suite, instance))")

    def close(self) -> None:
        self._con.close()

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()

    def put(self, row: dict) -> None:
        """Store one finished run (one transaction; replaces an earlier run of its key)."""
        rec = {k: row.get(k) for k in SCALARS}
        for k in ("found", "feasible"):
            if rec[k] is not None:
                rec[k] = int(bool(rec[k]))
        for k in ("objective", "claimed_objective", "f0", "max_residual", "kkt"):
            if rec[k] is not None:
                rec[k] = float(rec[k])  # sqlite stores inf as a REAL; NaN becomes NULL
        rec["finished"] = rec["finished"] or datetime.now(UTC).isoformat(timespec="seconds")
        for k in JSONS:
            v = row.get(k)
            rec[k] = None if v is None else json.dumps(_jsonable(v))
        rec["P"] = row.get("P")
        names = list(rec)
        with self._con:  # BEGIN ... COMMIT
            self._con.execute("BEGIN IMMEDIATE")
            self._con.execute(f"INSERT OR REPLACE INTO runs ({', '.join(names)}) VALUES "
                              f"({', '.join('?' * len(names))})", [rec[k] for k in names])
            self._con.execute(f"DELETE FROM claims WHERE {' AND '.join(f'{k} = ?' for k in KEY)}",
                              [rec[k] for k in KEY])  # the run is stored: its claim is done

    def claim(self, key: tuple, owner: str, seen: int | None) -> bool:
        """Claim the run ``key`` (``(suite, instance, method, settings, seed)``) for the
        sweep ``owner`` before it starts, in one transaction: ``False`` if another live sweep
        holds it, or if its stored row is no longer the one the sweep saw when it planned
        (``seen``, that row's id or ``None``: another sweep stored it since), so that two
        sweeps on one store share the work.  A claim whose process has ended (same host) is
        taken over."""
        where = " AND ".join(f"{k} = ?" for k in KEY)
        with self._con:
            self._con.execute("BEGIN IMMEDIATE")
            row = self._con.execute(f"SELECT id FROM runs WHERE {where}", key).fetchone()
            if row is not None and row[0] != seen:
                return False
            held = self._con.execute(f"SELECT owner, pid, host FROM claims WHERE {where}",
                                     key).fetchone()
            if held is not None and held[0] != owner and _alive(held[1], held[2]):
                return False
            self._con.execute(f"INSERT OR REPLACE INTO claims ({', '.join(KEY)}, owner, pid, "
                              "host, claimed) VALUES (?, ?, ?, ?, ?, ?, ?, ?, ?)",
                              [*key, owner, os.getpid(), socket.gethostname(),
                               datetime.now(UTC).isoformat(timespec="seconds")])
            return True

    def ids(self, suite: str) -> dict[tuple, int]:
        """``(instance, method, settings, seed) -> id`` of the stored runs of ``suite``."""
        rows = self._con.execute("SELECT instance, method, settings, seed, id FROM runs "
                                 "WHERE suite = ?", (suite,)).fetchall()
        return {tuple(r[:4]): r[4] for r in rows}

    def release(self, owner: str) -> None:
        """Drop the claims of ``owner`` that no stored run closed (an interrupted sweep)."""
        with self._con:
            self._con.execute("DELETE FROM claims WHERE owner = ?", (owner,))

    def keys(self, suite: str) -> dict[tuple, tuple[str, bool]]:
        """``(instance, method, settings, seed) -> (status, ok)`` of the stored runs, where
        ``ok`` means the run finished, was found and verified feasible."""
        cur = self._con.execute("SELECT instance, method, settings, seed, status, found, "
                                "feasible FROM runs WHERE suite = ?", (suite,))
        return {(i, m, s, int(e)): (st, st == "ok" and bool(f) and bool(fe))
                for i, m, s, e, st, f, fe in cur}

    def count(self, suite: str | None = None) -> int:
        q = "SELECT COUNT(*) FROM runs" + (" WHERE suite = ?" if suite else "")
        return self._con.execute(q, (suite,) if suite else ()).fetchone()[0]

    def set_known(self, suite: str, instance: str, *, lower_bound: float | None = None,
                  upper_bound: float | None = None, certified: bool = False,
                  source: str = "") -> None:
        """Record a lower bound / certified optimum (from :mod:`relaxations` bounds)."""
        with self._con:
            self._con.execute("BEGIN IMMEDIATE")
            self._con.execute("INSERT OR REPLACE INTO known VALUES (?, ?, ?, ?, ?, ?)",
                              (suite, instance, lower_bound, upper_bound, int(certified),
                               source))

    def put_bound(self, row: dict) -> None:
        """Store one lower-bound run (one transaction; replaces the earlier one)."""
        keys = ("suite", "instance", "method", "status", "lower_bound", "upper_bound", "gap",
                "certified", "seconds", "details_json", "commit_id", "finished")
        rec = dict(row)
        rec["details_json"] = json.dumps(_jsonable(rec.get("details_json") or {}))
        rec["finished"] = datetime.now(UTC).isoformat(timespec="seconds")
        rec["certified"] = int(bool(rec.get("certified")))
        with self._con:
            self._con.execute("BEGIN IMMEDIATE")
            self._con.execute(f"INSERT OR REPLACE INTO bounds ({', '.join(keys)}) VALUES "
                              f"({', '.join('?' * len(keys))})", [rec.get(k) for k in keys])

    def best_chain(self, suite: str, instance: str) -> tuple[np.ndarray | None, float]:
        """The stored chain with the smallest verified objective of an instance."""
        from .kinds import decode_array

        row = self._con.execute(
            "SELECT P, objective FROM runs WHERE suite = ? AND instance = ? AND status = 'ok' "
            "AND feasible = 1 AND P IS NOT NULL AND objective IS NOT NULL "
            "ORDER BY objective LIMIT 1", (suite, instance)).fetchone()
        return (None, np.inf) if row is None else (decode_array(row[0]), float(row[1]))

    def chain(self, row_id: int) -> np.ndarray | None:
        from .kinds import decode_array

        b = self._con.execute("SELECT P FROM runs WHERE id = ?", (row_id,)).fetchone()
        return None if b is None or b[0] is None else decode_array(b[0])


def load_results(path: str | Path, *, suite: str | None = None, known: bool = False,
                 bounds: bool = False):
    """The stored runs as a pandas DataFrame (JSON columns decoded; no chain blobs).

    Columns: the scalars of the store (``instance``, ``method``, ``settings``, ``status``,
    ``found``, ``feasible``, ``objective``, timings, counts...) and the decoded JSON
    ``instance_spec``, ``settings_spec``, ``native``, ``residuals``, ``trace``,
    ``versions``, ``machine``, ``extra``. :func:`bench.metrics.score` adds the scores.

    ``known=True`` returns the table of best lower bounds and certified optima instead;
    ``bounds=True`` every stored lower-bound run (one row per instance and method).
    """
    import pandas as pd

    path = Path(path)
    if path.is_dir():
        if not (path / STORE_NAME).exists() and _exports(path):
            return _load_exports(path, suite=suite, known=known, bounds=bounds)
        path = path / STORE_NAME
    if not path.exists():
        from .suites import SuiteError

        raise SuiteError(f"no results store at {path}, and no exported runs.csv below "
                         f"{path.parent}")
    con = sqlite3.connect(path)
    try:
        if known or bounds:
            q, args = f"SELECT * FROM {'known' if known else 'bounds'}", ()
            if suite:
                q, args = q + " WHERE suite = ?", (suite,)
            return pd.read_sql_query(q, con, params=args)
        cols = ", ".join(["id", *SCALARS, *JSONS])
        q = f"SELECT {cols} FROM runs" + (" WHERE suite = ?" if suite else "") + " ORDER BY id"
        df = pd.read_sql_query(q, con, params=(suite,) if suite else ())
    finally:
        con.close()
    for k in JSONS:
        name = {"instance_json": "instance_spec", "settings_json": "settings_spec"}.get(
            k, k.removesuffix("_json"))
        df[name] = [json.loads(v) if isinstance(v, str) else None for v in df.pop(k)]
    for k in ("found", "feasible"):
        df[k] = df[k].fillna(0).astype(bool)
    return df


# --- the exports: what a report commits, read back where there is no store ------------
DECODED = ("instance_spec", "settings_spec", "native", "residuals", "trace", "versions",
           "machine", "extra")
SCORES = ("best_known", "gap", "success", "correct", "charged_seconds", "certified")


def _encode(v) -> str:
    return json.dumps(_jsonable(v))


def _decode(v):
    """A JSON cell, or the Python ``repr`` of a dict that older exports wrote."""
    import ast
    import re

    if not isinstance(v, str) or not v:
        return None
    try:
        return json.loads(v)
    except ValueError:
        pass
    try:  # older exports: str(dict), with bare inf/nan
        return ast.literal_eval(re.sub(r"\bnan\b", "None", re.sub(r"\binf\b", "1e999", v)))
    except (ValueError, SyntaxError):
        return None


def export_suite(df, known, bounds, out: Path) -> None:
    """Write a suite's runs (every column but the chain, the scores included for readers),
    its known optima and its bounds as ``runs.csv``, ``known.csv``, ``bounds.csv`` in
    ``out``: what :func:`load_results` reads back (scores dropped, to be recomputed) where
    there is no store."""
    runs = df.assign(**{c: df[c].map(_encode) for c in DECODED if c in df.columns})
    runs.to_csv(out / "runs.csv", index=False)
    known.to_csv(out / "known.csv", index=False)
    bounds.to_csv(out / "bounds.csv", index=False)


def _exports(folder: Path) -> list[Path]:
    return sorted(folder.glob("*/runs.csv"))


def _load_exports(folder: Path, *, suite, known: bool, bounds: bool):
    import pandas as pd

    name = "known.csv" if known else "bounds.csv" if bounds else "runs.csv"
    # names and commit ids are text even where they read as numbers (commit 14389e2)
    text = {c: str for c in ("suite", "instance", "method", "settings", "commit_id")}
    frames = [pd.read_csv(p.parent / name, dtype=text) for p in _exports(folder)
              if (p.parent / name).exists()]
    frames = [f for f in frames if len(f)]
    if not frames:
        return pd.DataFrame(columns=_KNOWN_COLUMNS if known else _BOUND_COLUMNS if bounds
                            else ["suite"])
    df = pd.concat(frames, ignore_index=True)
    if suite:
        df = df[df["suite"] == suite].reset_index(drop=True)
    if known or bounds:
        return df
    df = df.drop(columns=[c for c in SCORES if c in df.columns])
    for c in DECODED:
        df[c] = [_decode(v) for v in df[c]] if c in df.columns else [None] * len(df)
    for k in ("found", "feasible"):
        df[k] = df[k].fillna(False).astype(bool)
    return df


_KNOWN_COLUMNS = ["suite", "instance", "lower_bound", "upper_bound", "certified", "source"]
_BOUND_COLUMNS = ["suite", "instance", "method", "status", "lower_bound", "upper_bound", "gap",
                  "certified", "seconds", "details_json", "commit_id", "finished"]
