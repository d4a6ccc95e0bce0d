"""``bench report``: Markdown report, CSV (and Parquet) export and profile plots of a suite."""

from __future__ import annotations

from datetime import UTC, datetime
from pathlib import Path

import numpy as np

from .metrics import (
    DEFAULT_SHIFT,
    NO_OBJECTIVE_KINDS,
    data_profile,
    performance_profile,
    score,
    solve_time_from_trace,
    summarize,
)
from .mutation import mutation_sections
from .store import STORE_NAME, StoreError, export_suite, load_results

__all__ = ["write_report"]

LIMITATIONS = [
    "Timings are wall-clock seconds of the solve inside the run's own process (problem "
    "construction, the common start and the independent verification are excluded; process "
    "start-up is excluded too). Two runs share the machine when `--jobs 2`, which slows both.",
    "Best known objectives are the best verified values of this store (or a certified optimum "
    "where the `known` table has one); a method that finds a better local optimum than all "
    "others changes every other method's gap.",
    "`found` is each method's own claim: our SQP and mirror descent claim success when the "
    "KKT residual is below `tol`, SciPy and IPOPT by their exit status.",
    "`slsqp-fd`, `trust-constr-fd` and `ipopt-casadi` evaluate the paper-literal dense Kronecker "
    "formula on the edge variables, `slsqp-fd-matrix` and `ipopt-casadi-matrix` on all n² "
    "entries of P_p (Problem 1 verbatim); their objective traces have only the start and the "
    "end point.",
]


def _fmt(v, spec: str) -> str:
    if v is None or (isinstance(v, float) and not np.isfinite(v)):
        return "" if v is None or np.isnan(v) else ("inf" if v > 0 else "-inf")
    return format(v, spec)


def _table(header: list[str], rows: list[list[str]], align: str | None = None,
           tex: list | None = None, caption: str = "") -> list[str]:
    """A Markdown table; with ``tex``, its booktabs LaTeX twin is appended there."""
    align = align or "|".join(["---"] + ["---:"] * (len(header) - 1))
    if tex is not None:
        tex.append(latex_table(caption, header, rows, align))
    return ["| " + " | ".join(header) + " |", "|" + align + "|",
            *("| " + " | ".join(r) + " |" for r in rows)]


_TEX_ESCAPES = str.maketrans({"_": r"\_", "%": r"\%", "&": r"\&", "#": r"\#",
                              "$": r"\$", "~": r"\textasciitilde{}"})


def _tex_cell(cell: str) -> str:
    """A Markdown cell in LaTeX: ``**b**`` bold, backticks typewriter, ``<=`` as ``\\le``."""
    import re

    out = []
    for k, part in enumerate(re.split(r"(`[^`]*`)", cell)):
        if k % 2:
            out.append(r"\texttt{" + part[1:-1].translate(_TEX_ESCAPES) + "}")
            continue
        part = part.translate(_TEX_ESCAPES).replace("<=", r"$\le$").replace(">=", r"$\ge$")
        out.append(re.sub(r"\*\*(.+?)\*\*", r"\\textbf{\1}", part))
    return "".join(out)


def latex_table(caption: str, header: list[str], rows: list[list[str]], align: str) -> str:
    """A booktabs ``table`` of the same cells as a Markdown table (``align`` its Markdown
    alignment row: ``---:`` right, else left)."""
    cols = "".join("r" if a.strip().endswith(":") else "l" for a in align.split("|"))
    L = [r"\begin{table}", r"\centering", rf"\caption{{{_tex_cell(caption)}}}",
         rf"\begin{{tabular}}{{{cols}}}", r"\toprule",
         " & ".join(_tex_cell(h) for h in header) + r" \\", r"\midrule",
         *(" & ".join(_tex_cell(c) for c in r) + r" \\" for r in rows),
         r"\bottomrule", r"\end{tabular}", r"\end{table}", ""]
    return "\n".join(L)


# Okabe & Ito's colour-blind-safe palette, crossed with line styles and markers: 24
# methods stay distinguishable in print, on screen and for colour-blind readers
PALETTE = ("#0072B2", "#D55E00", "#009E73", "#CC79A7", "#E69F00", "#56B4E9", "#000000",
           "#F0E442")
LINESTYLES = ("-", "--", ":")
MARKERS = ("o", "s", "^", "D", "v", "P", "X", "*")


def method_styles(methods: list[str]) -> dict[str, dict]:
    """A distinct (colour, line style, marker) for each method, in order."""
    out = {}
    for k, m in enumerate(methods):
        out[m] = {"color": PALETTE[k % len(PALETTE)],
                  "linestyle": LINESTYLES[(k // len(PALETTE)) % len(LINESTYLES)],
                  "marker": MARKERS[k % len(MARKERS)], "markevery": 40, "markersize": 4,
                  "linewidth": 1.4}
    return out


def _plots(df, out: Path) -> list[str]:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    files = []
    for st, g in df.groupby("settings"):
        times: dict = {}
        solved: dict = {1e-3: {}, 1e-6: {}}
        for m, gm in g.groupby("method", sort=False):
            times[m] = {r.instance + f"#{r.seed}": (float(r.solve_seconds) if r.success
                                                    else np.inf) for r in gm.itertuples()}
            for tau in solved:
                solved[tau][m] = {r.instance + f"#{r.seed}": solve_time_from_trace(
                    r.trace, float(r.f0) if r.f0 is not None else np.nan,
                    float(r.best_known), tau) for r in gm.itertuples()}
        styles = method_styles(list(times))
        fig, axes = plt.subplots(1, 3, figsize=(15, 5.2), constrained_layout=True)
        taus = np.logspace(0, 4, 400)
        prof = performance_profile(times, taus)
        for m, rho in prof.items():
            axes[0].plot(taus, rho, drawstyle="steps-post", label=m, **styles[m])
        axes[0].set(xscale="log", xlabel="performance ratio tau (time / fastest)",
                    ylabel="fraction of instances", ylim=(0, 1.02),
                    title=f"Dolan–Moré performance profile ({st})")
        finite = [t for d in solved[1e-3].values() for t in d.values() if np.isfinite(t)]
        lo = max(1e-4, min(finite) / 2) if finite else 1e-3
        hi = float(g["time_limit"].max())
        budgets = np.logspace(np.log10(lo), np.log10(hi), 400)
        for ax, tau in zip(axes[1:], solved, strict=True):
            for m, d in data_profile(solved[tau], budgets).items():
                ax.plot(budgets, d, drawstyle="steps-post", label=m, **styles[m])
            ax.set(xscale="log", xlabel="wall time budget (s)", ylim=(0, 1.02),
                   title=f"Moré–Wild data profile, tau = {tau:g}")
        # one legend for the three panels, below them: every line is told apart there
        fig.legend(*axes[0].get_legend_handles_labels(), loc="outside lower center",
                   ncol=min(6, len(styles)), fontsize=8, frameon=False)
        for ext in ("png", "svg"):
            p = out / f"profiles-{st}.{ext}"
            fig.savefig(p, dpi=130)
            files.append(p.name)
        plt.close(fig)
    return files


def _bounds_section(bounds, df, tex: list | None = None) -> list[str]:
    """Lower bound of every method per instance, with the gap to the best known."""
    methods = list(dict.fromkeys(bounds["method"]))
    best = bounds.groupby("instance")["upper_bound"].min().to_dict()  # verified incumbents
    if len(df):
        best.update({k: v for k, v in df.groupby("instance")["best_known"].first().items()
                     if np.isfinite(v)})
    L = ["## Lower bounds by method (`meetingtime bench bounds`)", "",
         "Each cell: lower bound, relative gap to the best known objective, seconds; "
         "**bold** = certified (gap <= 1e-4); `T` = time limit reached (the bound shown is "
         "SCIP's proven dual bound at that point). Methods: `relaxations/bounds/`.", ""]
    rows = []
    for inst, g in bounds.groupby("instance", sort=False):
        b = best.get(inst, np.nan)
        cells = [inst, _fmt(b, ".8g")]
        for m in methods:
            r = g[g["method"] == m]
            if r.empty or not np.isfinite(r["lower_bound"].astype(float)).any():
                cells.append("" if r.empty else str(r["status"].iloc[0])[:20])
                continue
            r = r.iloc[0]
            lb = float(r["lower_bound"])
            gap = (b - lb) / abs(b) if np.isfinite(b) else np.nan
            txt = f"{lb:.6g} ({_fmt(max(gap, 0.0), '.0e')}, {r['seconds']:.1f} s)"
            if r["certified"] or (np.isfinite(gap) and gap <= 1e-4):
                txt = f"**{txt}**"
            if "time" in str(r["status"]):
                txt += " T"
            cells.append(txt)
        rows.append(cells)
    L += _table(["instance", "best known", *(f"`{m}`" for m in methods)], rows,
                "---|" + "|".join(["---:"] * (1 + len(methods))), tex,
                "Lower bounds by method: bound (relative gap to the best known, seconds); "
                "bold: certified (gap <= 1e-4); T: time limit reached")
    n_cert = int(bounds.groupby("instance")["certified"].any().sum())
    L += ["", f"Certified global optima: {n_cert} of {bounds['instance'].nunique()} instances.",
          ""]
    return L


ACCURACY_TITLE = ("## Per instance: largest entrywise relative error against the 50-digit "
                  "referee", "`pi`: stationary distribution; `H`: first-passage times "
                  "`H[i, j]`, `i != j`; `M`: meeting times. `*`: within the goal 1e-10.", ".0e")
FUZZ_TITLE = ("## Per target: generated inputs and what became of them", "`refused`: the "
              "package's own error (the right answer to a bad input); `uncaught`: any other "
              "exception; `hangs`: an input past the limit; `accepted_invalid`: a wrong "
              "answer to an accepted input. `*`: no findings.", ".0f")


def _findings(df) -> list[str]:
    rows = [(r.instance, str(r.message)) for r in df.itertuples()
            if isinstance(r.message, str) and r.message]
    if not rows:
        return ["No findings: every input was answered or refused by the package's own "
                "error.", ""]
    return ["## Findings", "", *(f"- `{i}`: {m[:500]}" for i, m in rows), ""]


def _run_cell(r, metric: str, spec: str) -> str:
    """A design run's cell: ``T``/``C``/``E`` for a timeout, crash or error, else the metric,
    marked ``x`` (not verified feasible) or ``*`` (a success)."""
    mark = {"timeout": "T", "crash": "C", "error": "E"}.get(r["status"])
    if mark:
        return mark
    if not r["feasible"]:
        return " x"
    return _fmt(r[metric], spec) + (" *" if r["success"] else "")


def _per_instance(df, cell) -> list[str]:
    """A table with a row per instance and a column per method; ``cell(row)`` is a run's
    cell (empty where the method has no run of the instance)."""
    methods = list(dict.fromkeys(df["method"]))
    rows = []
    for inst, g in df.groupby("instance", sort=False):
        cells = [inst]
        for m in methods:
            r = g[g["method"] == m]
            cells.append("" if r.empty else cell(r.iloc[0]))
        rows.append(cells)
    return _table(["instance", *(f"`{m}`" for m in methods)], rows,
                  "---|" + "|".join(["---:"] * len(methods)))


def _residuals_section(df, title: tuple[str, str, str]) -> list[str]:
    """Each run's residuals (errors or counts) per instance and method."""

    def cell(r) -> str:
        if r["status"] != "ok":
            return r["status"]
        return (" / ".join(f"{k} {v:{title[2]}}" for k, v in (r["residuals"] or {}).items())
                + (" *" if r["feasible"] else ""))

    return [title[0], "", title[1], "", *_per_instance(df, cell), ""]


def write_report(results: str | Path, suite: str, out: str | Path | None = None,
                 shift: float = DEFAULT_SHIFT) -> Path:
    """Write ``<out>/report.md`` (default ``<results>/<suite>/``), its scoring and bounds
    tables in booktabs LaTeX (``tables.tex``), the exports ``runs.csv``, ``known.csv``,
    ``bounds.csv`` (``runs.parquet`` if pyarrow is installed) and the profile plots;
    returns the path of the report."""
    results = Path(results)
    out = Path(out) if out else (results if results.is_dir() else results.parent) / suite
    _check_exports(results, suite, out)
    df = load_results(results, suite=suite)
    known = load_results(results, suite=suite, known=True)
    bounds = load_results(results, suite=suite, bounds=True)
    out.mkdir(parents=True, exist_ok=True)
    df = score(df, known)
    export_suite(df, known, bounds, out)
    _parquet(df, out)
    L = [f"# Benchmark report: suite `{suite}`", ""]
    tex: list[str] = []  # the scoring and bounds tables in booktabs LaTeX (tables.tex)
    if df.empty:
        L += _bounds_only(results, suite, bounds, df, tex)
    else:
        L += _header(df, results, suite, shift)
        L += _summary_tables(df, shift, tex)
        if not df["kind"].isin(NO_OBJECTIVE_KINDS).all():  # objectives and their bounds
            L += _instances(df, known, tex)
        if len(bounds):
            L += _bounds_section(bounds, df, tex)
        if (df["kind"] == "accuracy").any():
            L += _residuals_section(df[df["kind"] == "accuracy"], ACCURACY_TITLE)
        if (df["kind"] == "fuzz").any():
            L += _residuals_section(df[df["kind"] == "fuzz"], FUZZ_TITLE)
            L += _findings(df[df["kind"] == "fuzz"])
        if (df["kind"] == "mutation").any():
            L += mutation_sections(df[df["kind"] == "mutation"])
        L += _per_instance_sections(df) + _failed(df) + _profiles(df, out) + _footer(df)
    (out / "report.md").write_text("\n".join(L) + "\n")
    if tex:
        (out / "tables.tex").write_text("% booktabs tables of report.md (\\usepackage{booktabs})"
                                        "\n\n" + "\n".join(tex))
    return out / "report.md"


def _check_exports(results: Path, suite: str, out: Path) -> None:
    """Refuse to overwrite a committed report from exports that predate the full one."""
    folder = results if results.is_dir() else results.parent
    if not (folder / STORE_NAME).exists() and (folder / suite / "runs.csv").exists() \
            and not (folder / suite / "bounds.csv").exists() and out == folder / suite:
        raise StoreError(f"the exports of suite {suite!r} in {str(folder)!r} predate the full "
                         "export (no bounds.csv, no traces): a report from them would lose "
                         "its bounds and profiles and overwrite the committed one; give --out "
                         "DIR, or rerun the suite")


def _parquet(df, out: Path) -> None:
    try:
        df.drop(columns=["trace", "versions", "machine"]).astype(
            {c: str for c in ("instance_spec", "settings_spec", "native", "residuals",
                              "extra")}).to_parquet(out / "runs.parquet")
    except ImportError:
        pass


def _bounds_only(results, suite: str, bounds, df, tex: list | None = None) -> list[str]:
    L = ["No design runs stored for this suite."]
    if len(bounds):
        L += ["", f"Generated by `meetingtime bench report --results {results} --suite "
              f"{suite}` on {datetime.now(UTC):%Y-%m-%d %H:%M UTC}; bounds computed at "
              f"commit(s) {', '.join(sorted(set(bounds['commit_id'].dropna())))}. Best "
              "known = the verified objective of the SQP multistart incumbent.", "",
              *_bounds_section(bounds, df, tex)]
    return L


def _header(df, results, suite: str, shift: float) -> list[str]:
    """How the runs were made: command, dates, commits, machine, versions, limits, scoring."""
    mach = df["machine"].iloc[-1] or {}
    vers = df["versions"].iloc[-1] or {}
    commits = sorted(set(df["commit_id"].dropna()))
    return [f"Generated by `meetingtime bench report --results {results} --suite {suite}` on "
            f"{datetime.now(UTC):%Y-%m-%d %H:%M UTC}.",
            f"Runs: {len(df)} ({df['finished'].min()} to {df['finished'].max()}), commit(s) "
            f"{', '.join(f'`{c}`' for c in commits)}, executor(s) "
            f"{', '.join(sorted(set(df['executor'].dropna())))}.",
            f"Machine: {mach.get('cpu')}; BLAS {mach.get('blas')}; {mach.get('platform')}.",
            "Versions: " + ", ".join(f"{k} {v}" for k, v in vers.items() if v) + ".",
            "Per-run wall-clock limit: "
            f"{', '.join(f'{t:g} s' for t in sorted(set(df['time_limit'])))} (the method is "
            "told the limit; its process is killed min(30 s, 2 s + limit) after it).", "",
            "Scoring (see `bench/metrics.py`): **found** = the method claims success; "
            "**success** = the chain re-verified feasible by the core and the recomputed "
            "objective within the preset's relative gap of the best known; **correct** = found "
            "and successful, as a share of found. Times are shifted geometric means of the "
            f"solve time with shift {shift:g} s, failures charged the time limit; `ratio` is "
            "relative to the best method of the preset. Each design run of a built-in method "
            "is preceded, in its process, by an untimed warm-up solve of the 2 x 2 grid with "
            "the same method and QP backend (imports and one-time initialisation are not "
            "solve time).", ""]


def _summary_tables(df, shift: float, tex: list | None = None) -> list[str]:
    """One table per settings preset: found, success, correct, times, gaps, failures."""
    L = []
    for st, g in summarize(df, shift).groupby("settings", sort=False):
        s0 = df[df["settings"] == st]["settings_spec"].iloc[0]
        L += [f"## Settings `{st}` (tol {s0['tol']:g}, QP eps {s0['qp_eps']:g}, gap "
              f"{s0['gap']:g}, feasibility {s0['feas']:g})", ""]
        g = g.sort_values(["success_pct", "sgm_seconds"], ascending=[False, True])
        L += _table(["method", "runs", "found %", "success %", "correct %", "time (s, SGM)",
                     "ratio", "median gap", "max gap", "timeouts", "crashes", "errors"],
                    [[f"`{r.method}`", str(r.runs), f"{r.found_pct:.0f}",
                      f"{r.success_pct:.0f}", _fmt(r.correct_pct, ".0f"),
                      f"{r.sgm_seconds:.3f}", f"{r.sgm_ratio:.1f}", _fmt(r.median_gap, ".1e"),
                      _fmt(r.max_gap, ".1e"), str(r.timeouts), str(r.crashes),
                      str(r.errors)] for r in g.itertuples()],
                    "---|" + "|".join(["---:"] * 11), tex,
                    f"Settings `{st}`: success is verified feasibility within the gap of the "
                    "best known; time: shifted geometric mean, failures charged the limit")
        L.append("")
    return L


def _instances(df, known, tex: list | None = None) -> list[str]:
    """Per instance: the best known objective, the best lower bound, who reached it."""
    kn = {r.instance: r for r in known.itertuples()} if len(known) else {}
    rows = []
    for inst, g in df.groupby("instance", sort=False):
        k = kn.get(inst)
        best = g["best_known"].iloc[0]
        lb = None if k is None or k.lower_bound is None else float(k.lower_bound)
        bestm = g[g["success"]].sort_values("objective")["method"].head(3).tolist()
        ns = g["n"].dropna()  # (a run killed at its time limit records no n)
        rows.append([inst, str(int(ns.iloc[0])) if len(ns) else "", _fmt(best, ".10g"),
                     _fmt(lb, ".10g"),
                     "" if lb is None else _fmt((best - lb) / abs(best), ".1e"),
                     "yes" if g["certified"].iloc[0] else "",
                     f"{int(g['success'].sum())}/{len(g)}", ", ".join(bestm)])
    return ["## Instances: best known objective and lower bounds", "",
            *_table(["instance", "n", "best known", "lower bound", "rel. gap", "certified",
                     "successful runs", "reached by"], rows,
                    "---|" + "|".join(["---:"] * 6) + "|---", tex,
                    "Instances: best known objective and lower bounds"), ""]


def _per_instance_sections(df) -> list[str]:
    metrics = [("solve_seconds", "solve time (s)", ".3f")]
    if not df["kind"].isin(NO_OBJECTIVE_KINDS).all():
        metrics.append(("gap", "relative gap to best known", ".1e"))
    L = []
    for metric, label, spec in metrics:
        for st, g in df.groupby("settings", sort=False):
            L += [f"## Per instance: {label}, settings `{st}`", "",
                  "Failed runs are marked: `T` timeout, `C` crash, `E` error, `x` not "
                  "verified feasible, `*` a success.", ""]
            L += _per_instance(g, lambda r, metric=metric, spec=spec: _run_cell(r, metric,
                                                                            spec))
            L.append("")
    return L


def _failed(df) -> list[str]:
    fails = df[df["status"] != "ok"]
    if not len(fails):
        return []
    return ["## Failed runs", "",
            *_table(["instance", "method", "settings", "status", "error"],
                    [[r.instance, f"`{r.method}`", r.settings, r.status,
                      str(r.error or "")[:160].replace("|", "/").replace("\n", " ")]
                     for r in fails.itertuples()], "---|---|---|---|---"), ""]


def _profiles(df, out: Path) -> list[str]:
    if not (df["kind"] == "design").any():
        return []
    files = _plots(df[df["kind"] == "design"], out)
    return ["## Profiles", "", *(f"![profiles]({f})" for f in files if f.endswith(".png")),
            "", "SVG versions: " + ", ".join(f"`{f}`" for f in files if f.endswith(".svg")),
            ""]


def _footer(df) -> list[str]:
    return ["## Known limitations", "", *(f"- {x}" for x in LIMITATIONS), "",
            f"Raw tables: `runs.csv` ({len(df)} rows; every column of the store but the "
            "chains, JSON cells as JSON), `known.csv`, `bounds.csv`: `bench report` and "
            "`bench.load_results` read them back where there is no store."]
