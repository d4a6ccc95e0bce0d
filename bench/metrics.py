"""Scoring independent of what solvers claim, and the aggregate metrics of the report.

Scoring (:func:`score`)
    ``found``: the method says it succeeded. ``success``: the run finished, its chain was
    verified feasible by the core to the preset's ``feas`` and its *recomputed* objective is
    within the preset's relative ``gap`` of the instance's best known objective
    (``linsolve``: of the most accurate run's value; ``qp``: every QP of the sequence within
    the residual threshold). ``correct``: ``found`` and ``success`` — the *correct rate* is
    ``correct / found``, how often a claimed success is real.

Best known objective
    The smallest verified-feasible finite objective of any run of the instance (any method,
    any preset), replaced by a certified global optimum where the ``known`` table has one.

Shifted geometric mean (:func:`shifted_geomean`)
    ``exp(mean(log(t_i + s))) - s`` with failures charged the time limit. qpbenchmark's
    fixed ``s = 10 s`` flattens every sub-second run to the same value; we use
    ``s = 0.01 s`` by default — the order of a single meeting-time evaluation of the
    smallest paper instances and of the run-to-run jitter of Python-level timings, so
    differences below it are not resolved while ratios of 0.05 s vs 1 s runs still show
    (``--shift`` to change).

Profiles
    Dolan–Moré performance profiles ``rho_s(tau) = |{p : t_ps <= tau min_s t_ps}| / |P|``
    over successful runs (failures count as never solved), and Moré–Wild data profiles
    with the convergence test ``f(x) <= f_L + tau (f(x0) - f_L)`` (``f_L`` the best known
    objective, ``x0`` the common start) on each run's trace of best feasible objective
    over time: ``d_s(t)`` is the fraction of instances solved within ``t`` seconds. (The
    Moré–Wild budget in simplex gradients suits derivative-free methods; ours use
    derivatives of very different costs, so the budget is wall time.)
"""

from __future__ import annotations

import numpy as np

__all__ = ["DEFAULT_SHIFT", "data_profile", "performance_profile", "score",
           "shifted_geomean", "summarize"]

NO_OBJECTIVE_KINDS = ("qp", "accuracy", "fuzz", "mutation")
"""Suite kinds whose runs have no objective: a run's success is its own check."""

DEFAULT_SHIFT = 0.01


def shifted_geomean(times, shift: float = DEFAULT_SHIFT) -> float:
    """``exp(mean(log(t + shift))) - shift`` (``nan`` for no data)."""
    t = np.asarray(list(times), float)
    if t.size == 0:
        return float("nan")
    if np.any(t < 0) or not np.all(np.isfinite(t)):
        raise ValueError("times must be finite and nonnegative (charge failures the limit)")
    return float(np.exp(np.mean(np.log(t + shift))) - shift)


def score(df, known=None):
    """Add ``best_known``, ``gap``, ``success``, ``correct`` and ``charged_seconds``
    columns to a results DataFrame (see the module docstring); returns a copy."""
    import pandas as pd

    df = df.copy()
    if df.empty:
        for c in ("best_known", "gap", "success", "correct", "charged_seconds", "certified"):
            df[c] = pd.Series(dtype=float)
        return df
    finite = np.isfinite(df["objective"].astype(float))
    # qp, accuracy, fuzz and mutation runs have no objective: their success is their own
    # check
    # (residuals within threshold; entrywise error within the goal; no findings)
    no_objective = df["kind"].isin(NO_OBJECTIVE_KINDS)
    ok = (df["status"] == "ok") & df["feasible"] & (finite | no_objective)
    best = {}
    for (suite, inst, kind), g in df.groupby(["suite", "instance", "kind"]):
        good = g[ok.loc[g.index]]
        if kind == "linsolve" and not good.empty:
            best[(suite, inst)] = float(good.sort_values("max_residual")["objective"].iloc[0])
        elif not good.empty:
            best[(suite, inst)] = float(good["objective"].min())
    certified = {}
    if known is not None and len(known):
        for r in known.itertuples():
            if r.certified and r.upper_bound is not None and np.isfinite(r.upper_bound):
                certified[(r.suite, r.instance)] = float(r.upper_bound)
    best.update(certified)
    df["best_known"] = [best.get((s, i), np.nan) for s, i in zip(df["suite"], df["instance"],
                                                                  strict=True)]
    df["certified"] = [(s, i) in certified for s, i in zip(df["suite"], df["instance"],
                                                           strict=True)]
    obj = df["objective"].astype(float)
    with np.errstate(invalid="ignore", divide="ignore"):
        df["gap"] = np.where(ok, (obj - df["best_known"]) / np.abs(df["best_known"]), np.nan)
    tol = np.array([s.get("gap", 1e-6) if isinstance(s, dict) else 1e-6
                    for s in df["settings_spec"]])
    gap_ok = np.where(no_objective, True, np.abs(df["gap"].fillna(np.inf)) <= tol)
    df["success"] = ok & gap_ok
    df["correct"] = df["found"] & df["success"]
    t = df["solve_seconds"].astype(float)
    df["charged_seconds"] = np.where(df["success"], t.fillna(df["time_limit"]),
                                     df["time_limit"].astype(float))
    return df


def summarize(df, shift: float = DEFAULT_SHIFT):
    """Per (settings, method): runs, found %, success %, correct %, shifted geometric mean
    of the charged time, its ratio to the best method's, median/max gap, timeouts, crashes."""
    import pandas as pd

    rows = []
    for (st, m), g in df.groupby(["settings", "method"], sort=False):
        nf = int(g["found"].sum())
        rows.append({
            "settings": st, "method": m, "runs": len(g),
            "found_pct": 100 * g["found"].mean(), "success_pct": 100 * g["success"].mean(),
            "correct_pct": 100 * g["correct"].sum() / nf if nf else np.nan,
            "sgm_seconds": shifted_geomean(g["charged_seconds"], shift),
            "median_gap": float(np.nanmedian(g["gap"])) if g["gap"].notna().any() else np.nan,
            "max_gap": float(np.nanmax(g["gap"])) if g["gap"].notna().any() else np.nan,
            "timeouts": int((g["status"] == "timeout").sum()),
            "crashes": int((g["status"] == "crash").sum()),
            "errors": int((g["status"] == "error").sum()),
        })
    out = pd.DataFrame(rows)
    if not out.empty:
        out["sgm_ratio"] = out["sgm_seconds"] / out.groupby("settings")["sgm_seconds"] \
            .transform("min")
    return out


def performance_profile(times: dict[str, dict[str, float]], taus):
    """Dolan–Moré profile. ``times[method][instance]``: time of a *successful* run, or
    ``inf``/missing for a failure. Returns ``{method: rho(taus)}``."""
    methods = list(times)
    insts = sorted({p for m in methods for p in times[m]})
    T = np.array([[times[m].get(p, np.inf) for p in insts] for m in methods], float)
    best = T.min(axis=0) if len(methods) else np.array([])
    with np.errstate(invalid="ignore", divide="ignore"):
        R = np.where(np.isfinite(T), T / np.maximum(best, 1e-300), np.inf)
    taus = np.asarray(taus, float)
    n = max(1, len(insts))
    return {m: (R[k][None, :] <= taus[:, None]).sum(1) / n for k, m in enumerate(methods)}


def solve_time_from_trace(trace, f0: float, f_L: float, tau: float) -> float:
    """First time the trace satisfies ``f <= f_L + tau (f0 - f_L)`` (``inf`` if never)."""
    if trace is None or not np.isfinite(f0) or not np.isfinite(f_L):
        return np.inf
    target = f_L + tau * max(f0 - f_L, 0.0)
    for t, f in trace:
        if f <= target + 1e-12 * abs(f_L):
            return float(t)
    return np.inf


def data_profile(solve_times: dict[str, dict[str, float]], budgets):
    """Moré–Wild data profile over wall time: ``{method: d(budgets)}``, the fraction of
    instances whose convergence test was met within each budget."""
    out = {}
    insts = sorted({p for m in solve_times for p in solve_times[m]})
    n = max(1, len(insts))
    b = np.asarray(budgets, float)
    for m, d in solve_times.items():
        t = np.array([d.get(p, np.inf) for p in insts], float)
        out[m] = (t[None, :] <= b[:, None]).sum(1) / n
    return out
