"""Mutation testing of the numerical core, the certificates and the bench metrics.

A mutant is the package with one small plausible bug planted (an operator swapped, a
constant changed, an argument dropped, a branch forced); the tests *kill* it when one of
them fails.  The *score* of a module is killed / (mutants - equivalent), where an
equivalent mutant is one no test can kill because it computes the same thing (listed,
with the reason, in ``mutation_survivors.yaml`` beside the suites).  Every other survivor
is a test gap: it is reported with its diff until a test kills it.

The mutants are made and run by mutmut (3.x; ``pip install mutmut``).  Each mutant runs
only the tests that call the function it mutates, fastest first, and stops at the first
failure (mutmut's own test selection).  mutmut imports the mutated package from a copy of
the source tree, so :func:`build_tree` lays the package out flat there (the design card's
folders ``solvers/``, ``relaxations/``, ``bench/`` and ``paper_figures/`` as the
subpackages they are installed as), copies the checkout's ``tests/`` and writes the
configuration of one :data:`GROUPS` entry.  A group is an instance of the ``mutation``
suite; its tests are those that exercise its modules, without the ones that only run
in a child process (the harness's isolated runs), where no mutant is active.
"""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
import time
from pathlib import Path

from meetingtime.errors import MeetingTimeError

__all__ = ["GROUPS", "MutationError", "build_tree", "collect", "explanations",
           "run_group"]


class MutationError(MeetingTimeError):
    """A mutation run that cannot be set up (no mutmut, no checkout with tests)."""


_CORE_TESTS = ("tests/test_contracts.py", "tests/test_chains_graphs.py",
               "tests/test_meeting_methods.py", "tests/test_gradients.py",
               "tests/test_certificates.py", "tests/test_symmetry.py",
               "tests/test_accuracy.py", "tests/test_paper_results.py")
_STACK = ("tests/test_accuracy.py::test_the_fallback_warning_points_at_the_callers_line",)
_SLOW_CORE = ("tests/test_meeting_methods.py::test_problem_eval_kernel_gives_the_same_"
              "objective_and_gradient",
              "tests/test_meeting_methods.py::test_evader_kernel_capacitance_approaches_the_"
              "exact_matrix", *_STACK)

GROUPS: dict[str, dict] = {
    "chains": {"modules": ("chains.py", "reduction.py", "finiteness.py", "simulation.py",
                           "symmetry.py"),
               "tests": _CORE_TESTS, "deselect": _SLOW_CORE},
    "meeting": {"modules": ("meeting.py", "linsolve/__init__.py", "linsolve/base.py",
                            "linsolve/dense.py", "linsolve/sparse.py"),
                "tests": _CORE_TESTS, "deselect": _SLOW_CORE},
    "problem": {"modules": ("problem.py",), "tests": _CORE_TESTS, "deselect": _SLOW_CORE},
    "bounds": {"modules": ("relaxations/bounds/*",),
               "tests": ("tests/test_certificates.py", "tests/test_bounds.py",
                         "tests/test_paper_results.py"),
               "deselect": tuple(f"tests/test_bounds.py::test_every_bound_is_below_every_"
                                 f"feasible_pursuer[{c}]"
                                 for c in ("grid2x3-entropy", "grid2x3-rw", "ring4-rw"))},
    "metrics": {"modules": ("bench/metrics.py",),
                "tests": ("tests/test_metrics.py", "tests/test_certificates.py",
                          "tests/test_bench_harness.py"),
                "k": "not test_bench_harness or geomean or profiles or ert_and or speedups "
                     "or repeats or report_names or profile_plot or header",
                "deselect": ()},
    "krylov": {"modules": ("linsolve/krylov.py", "linsolve/stein.py"),
               "tests": _CORE_TESTS, "deselect": _STACK},
}
"""Each group: the modules mutated (paths inside the package, globs allowed), the test
files run against them (``k``: a pytest ``-k`` filter of them) and the tests left out:
one that inspects the call stack (mutmut's trampolines add frames to it), and the slowest
(tens of seconds each, a cost every surviving mutant of the group would pay), whose
modules faster tests of the group cover."""

DISABLED_MUTATIONS = ("string",)
"""mutmut's mutation types not made: ``string`` (a literal's text wrapped in ``XX`` or its
case changed) changes messages and labels, not what is computed; the fuzz suite checks
that every refusal is the package's own typed error, and the tests match the messages'
key words."""

TIMEOUT = (4.0, 5.0)
"""A mutant's time limit: 4 x its tests' time unmutated + 5 s (mutmut's default, 15 x + 1 s,
lets a mutant that loops for ever hold a core for minutes); a mutant that hits it is
killed (``timeout``)."""

_THREAD_VARS = ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS",
                "VECLIB_MAXIMUM_THREADS", "NUMEXPR_NUM_THREADS")
_SUBPACKAGES = ("solvers", "relaxations", "bench", "paper_figures")
_STATUS = {1: "killed", 3: "killed", 0: "survived", 5: "no tests", 33: "no tests",
           34: "skipped", 36: "timeout", -24: "timeout", 24: "timeout", 152: "timeout",
           255: "timeout", -11: "segfault", -9: "segfault", None: "not checked"}


def _checkout() -> Path:
    """The source checkout the package runs from (its ``tests/`` are mutmut's)."""
    import meetingtime

    root = Path(meetingtime.__file__).resolve().parent.parent
    if not (root / "tests" / "conftest.py").exists():
        raise MutationError(f"mutation testing needs the source checkout with its tests/; "
                            f"the package runs from {root}, which has none (install the "
                            "checkout with pip install -e)")
    return root


def _package_dirs() -> dict[str, Path]:
    import importlib

    import meetingtime

    dirs = {"": Path(meetingtime.__file__).resolve().parent}
    for sub in _SUBPACKAGES:
        mod = importlib.import_module(f"meetingtime.{sub}")
        dirs[sub] = Path(mod.__file__).resolve().parent
    return dirs


def _mutmut_config(group: dict) -> str:
    sel = list(group["tests"])
    for d in group.get("deselect", ()):
        sel += ["--deselect", d]
    if group.get("k"):
        sel += ["-k", group["k"]]
    only = [f"meetingtime/{m}" for m in group["modules"]]
    return ("[tool.mutmut]\n"
            'source_paths = ["meetingtime/"]\n'
            f"only_mutate = {json.dumps(only)}\n"
            'pytest_add_cli_args = ["-p", "no:cacheprovider", "--hypothesis-seed=0", '
            '"-W", "ignore"]\n'
            f"pytest_add_cli_args_test_selection = {json.dumps(sel)}\n"
            f"disable_mutation_types = {json.dumps(list(DISABLED_MUTATIONS))}\n"
            f"timeout_multiplier = {TIMEOUT[0]}\ntimeout_constant = {TIMEOUT[1]}\n"
            # each mutant forks from mutmut's fork server, a process that has only collected
            # the tests: forked from the process that ran them (mutmut's default) a mutant
            # inherited its threads' locks and could wait on one for ever, and the time
            # limit then counted the hang as a kill
            'process_isolation = "forkserver"\n')


def build_tree(dest: str | Path, group: str) -> Path:
    """Lay out the package flat in ``dest`` with the checkout's tests and the mutmut
    configuration of ``group``; returns ``dest``."""
    if group not in GROUPS:
        raise MutationError(f"unknown mutation group {group!r}; groups are {sorted(GROUPS)}")
    dest = Path(dest)
    root = _checkout()
    ignore = shutil.ignore_patterns("__pycache__", "*.pyc", "results")
    dirs = _package_dirs()
    shutil.copytree(dirs[""], dest / "meetingtime", ignore=ignore, dirs_exist_ok=True)
    for sub in _SUBPACKAGES:
        shutil.copytree(dirs[sub], dest / "meetingtime" / sub, ignore=ignore,
                        dirs_exist_ok=True)
    shutil.copytree(root / "tests", dest / "tests", ignore=ignore, dirs_exist_ok=True)
    (dest / "pyproject.toml").write_text(_mutmut_config(GROUPS[group]))
    return dest


def _mutmut() -> list[str]:
    exe = Path(sys.executable).with_name("mutmut")
    if not exe.exists():
        raise MutationError("mutation testing needs mutmut 3 in this environment: "
                            "pip install 'mutmut>=3.3'")
    return [str(exe)]


def collect(tree: str | Path) -> dict:
    """Per module: mutants and their statuses; and the surviving mutants' names.

    Read from mutmut's record of the run (``mutants/<module>.meta``)."""
    tree = Path(tree)
    modules: dict[str, dict[str, int]] = {}
    survivors: list[str] = []
    for meta in sorted((tree / "mutants" / "meetingtime").rglob("*.py.meta")):
        rel = meta.relative_to(tree / "mutants").as_posix()[: -len(".meta")]
        codes = json.loads(meta.read_text())["exit_code_by_key"]
        counts: dict[str, int] = {}
        for name, code in codes.items():
            status = _STATUS.get(code, "suspicious")
            counts[status] = counts.get(status, 0) + 1
            if status in ("survived", "no tests"):
                survivors.append(name)
        modules[rel] = counts
    return {"modules": modules, "survivors": sorted(survivors)}


def _functions(path: Path) -> dict[str, str]:
    """Every function (methods included) of a mutated file by name, as source lines."""
    import ast

    src = path.read_text()
    lines = src.splitlines()
    out = {}
    for node in ast.walk(ast.parse(src)):
        if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef)):
            out[node.name] = "\n".join(lines[node.lineno - 1: node.end_lineno])
    return out


def diffs(tree: str | Path, names: list[str]) -> dict[str, str]:
    """The changed lines of each mutant against its original (``-``/``+`` lines), read
    from mutmut's mutated files, where mutant ``mod.x_f__mutmut_3`` (of a method,
    ``mod.xǁCǁf__mutmut_3``) is a function of that name beside ``x_f__mutmut_orig``."""
    import difflib

    tree = Path(tree)
    cache: dict[str, dict[str, str]] = {}
    out = {}
    for name in names:
        mod, _, fn = name.rpartition(".")
        path = tree / "mutants" / (mod.replace(".", "/") + ".py")
        if not path.exists():  # a package's __init__.py
            path = tree / "mutants" / mod.replace(".", "/") / "__init__.py"
        if mod not in cache:
            cache[mod] = _functions(path) if path.exists() else {}
        funcs = cache[mod]
        stem = fn.rsplit("__mutmut_", 1)[0]
        plain = stem.split("ǁ")[-1] if "ǁ" in stem else stem.removeprefix("x_")
        # both defs under the function's own name: a changed default shows in the def
        orig = funcs.get(stem + "__mutmut_orig", "").replace(stem + "__mutmut_orig", plain, 1)
        new = funcs.get(fn, "").replace(fn, plain, 1)
        d = [ln for ln in difflib.unified_diff(orig.splitlines(), new.splitlines(),
                                                lineterm="", n=0)
             if ln[:1] in "+-" and not ln.startswith(("+++", "---"))]
        out[name] = "\n".join(ln[0] + " " + ln[1:].strip() for ln in d)[:600]
    return out


def explanations() -> dict[str, str]:
    """The maintainers' word on each known survivor, by mutant name.

    ``mutation_survivors.yaml`` (beside the suites) is a list of entries, each a reason and
    the mutants it covers, by function and mutant number::

        - why: "equivalent: the diagonal is never read (pivots are off-diagonal sums)"
          mutants:
            meetingtime.reduction.x_gth_ldu: [7, 10]

    A reason starting with ``equivalent`` takes the mutant out of the score's
    denominator; any other reason (a test gap known and left) keeps it a survivor."""
    import yaml

    path = Path(__file__).with_name("suites") / "mutation_survivors.yaml"
    if not path.exists():
        return {}
    out = {}
    for entry in yaml.safe_load(path.read_text()) or []:
        for func, numbers in entry["mutants"].items():
            for k in numbers:
                out[f"{func}__mutmut_{k}"] = entry["why"]
    return out


def score(counts: dict[str, int], equivalent: int = 0) -> float:
    """killed / (mutants - equivalent - skipped - not checked), in [0, 1]: a run stopped
    at its time limit is scored on the mutants it checked (the report counts the rest)."""
    total = (sum(counts.values()) - equivalent - counts.get("skipped", 0)
             - counts.get("not checked", 0))
    killed = counts.get("killed", 0) + counts.get("timeout", 0) + counts.get("segfault", 0)
    if total <= 0:  # every mutant equivalent (1), or none checked yet (no score)
        return float("nan") if counts.get("not checked", 0) else 1.0
    return killed / total


def run_group(group: str, workdir: str | Path, max_children: int = 2,
              time_limit: float = 4 * 3600.0) -> dict:
    """Build the tree of ``group`` in ``workdir``, run mutmut there and collect.

    Returns :func:`collect`'s dict with ``seconds``, the survivors' diffs and the
    mutmut exit code; a timed-out run keeps what finished (mutmut records each mutant as
    it ends) and says so."""
    tree = build_tree(workdir, group)
    # one BLAS/OpenMP thread: mutmut forks each mutant from a process that ran the tests,
    # and a fork taken while a thread pool holds a lock deadlocks (asleep, so no CPU
    # limit ends it); each mutant has a core of its own anyway
    env = {**os.environ, "PYTHONHASHSEED": "0", **{v: "1" for v in _THREAD_VARS}}
    t0 = time.perf_counter()
    try:
        r = subprocess.run([*_mutmut(), "run", "--max-children", str(max_children)],
                           cwd=tree, env=env, capture_output=True, text=True,
                           timeout=time_limit)
        code, tail = r.returncode, (r.stdout + r.stderr)[-3000:]
    except subprocess.TimeoutExpired:
        code, tail = None, "timed out"
    out = collect(tree)
    out.update(seconds=time.perf_counter() - t0, exit_code=code, log_tail=tail,
               diffs=diffs(tree, out["survivors"]))
    return out


MUTATION_GOAL = 0.95
"""The score every group must reach (the issue's goal), every survivor explained."""


def summarise(out: dict) -> dict:
    """Scores per module and overall, with the survivors split by the maintainers' word
    (:func:`explanations`): an ``equivalent: ...`` survivor leaves the score's
    denominator; every other survivor is *unexplained* and fails the run."""
    words = explanations()
    module_of = {}
    for name in out["survivors"]:
        module_of[name] = name.split(".x_")[0].split(".xǁ")[0]
    survivors = [{"name": n, "diff": out["diffs"].get(n, ""), "why": words.get(n, "")}
                 for n in out["survivors"]]
    equivalent = [s for s in survivors if s["why"].startswith("equivalent")]
    modules = {}
    for rel, counts in out["modules"].items():
        mod = rel[: -len(".py")].replace("/", ".").removesuffix(".__init__")
        eq = sum(1 for s in equivalent if module_of[s["name"]] == mod)
        unexplained = sum(1 for s in survivors if not s["why"] and module_of[s["name"]] == mod)
        modules[rel] = {**counts, "equivalent": eq, "unexplained": unexplained,
                        "score": score(counts, eq)}
    total: dict[str, int] = {}
    for counts in out["modules"].values():
        for k, v in counts.items():
            total[k] = total.get(k, 0) + v
    return {"mutants": sum(total.values()), "killed": total.get("killed", 0),
            "survived": total.get("survived", 0), "no_tests": total.get("no tests", 0),
            "timeout": total.get("timeout", 0), "equivalent": len(equivalent),
            "score": score(total, len(equivalent)), "modules": modules,
            "survivors": survivors,
            "unexplained": [s["name"] for s in survivors if not s["why"]]}


def _module_rows(rows) -> list[str]:
    L = ["| group | module | mutants | not checked | killed | timeout | survived | no tests "
         "| equivalent | unexplained | score |",
         "|---|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|"]
    for r in rows:
        for mod, c in sorted(((r["extra"] or {}).get("modules") or {}).items()):
            total = sum(v for k, v in c.items() if k not in ("equivalent", "unexplained",
                                                              "score"))
            cells = [c.get(k, 0) for k in ("not checked", "killed", "timeout", "survived",
                                           "no tests", "equivalent")]
            cells.append(c.get("unexplained", ""))
            L.append(f"| {r['instance']} | `{mod}` | {total} | "
                     + " | ".join(str(v) for v in cells) + f" | {100 * c['score']:.1f} % |")
    return L


def _html(text: str) -> str:
    return text.replace("&", "&amp;").replace("<", "&lt;").replace(">", "&gt;") \
        .replace("|", "&#124;")


def _rederived(extra: dict) -> dict:
    """A stored run's summary with today's explanations (``mutation_survivors.yaml``):
    the run stores its raw counts and survivors, the reasons are read when reporting."""
    _derived = ("equivalent", "unexplained", "score")
    modules = {rel: {k: v for k, v in c.items() if k not in _derived}
               for rel, c in (extra.get("modules") or {}).items()}
    surv = extra.get("survivors") or []
    return summarise({"modules": modules, "survivors": [s["name"] for s in surv],
                      "diffs": {s["name"]: s.get("diff", "") for s in surv}})


def mutation_sections(df) -> list[str]:
    """The report's sections for ``mutation`` runs: the score of every module, then every
    survivor with its diff and the maintainers' word on it (read now, not at the run)."""
    rows = []
    for _, r in df.iterrows():
        s = _rederived(r["extra"] or {})
        rows.append({"instance": r["instance"], "extra": s})
    L = ["## Mutation score per module", "",
         "score = (killed + timeout) / (mutants - equivalent - not checked); *not checked*: "
         "a mutant its run did not reach before its time limit; a survivor is *equivalent* "
         "when no test can tell it from the original (the reason is given below); "
         "*unexplained*: a survivor nobody has looked at yet — a test gap until a test kills "
         "it or a reason is given; `no tests`: a mutant no test of its group runs. Each "
         "group's score is for the tests of its run's commit (the report's header).", "",
         *_module_rows(rows), "",
         "## Surviving mutants", "",
         "Each with its changed lines and why it survives; *unexplained* is a test gap.", ""]
    for r in rows:
        surv = r["extra"]["survivors"]
        if not surv:
            continue
        L += [f"### Group `{r['instance']}`: {len(surv)} survivors", "",
              "| mutant | change | why |", "|---|---|---|"]
        for s in surv:
            change = "<br>".join(f"<code>{_html(ln)}</code>" for ln in s["diff"].splitlines())
            L.append(f"| `{s['name']}` | {change} | {s['why'] or '*unexplained*'} |")
        L.append("")
    return L
