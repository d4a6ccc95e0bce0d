"""A fixed sample of mutants, each of which the suite must kill (the CI slice of the
``mutation`` suite, ``meetingtime bench run --suite mutation``).

Each mutant is one plausible bug planted in a copy of the package (one line changed, as
mutmut changes it), then the tests named beside it are run against the copy in a fresh
interpreter: they must *fail*, and fail as tests (pytest's exit code 1, not a collection
or import error).  The sample spans the Kronecker solve, the deflated Stein operator, the
adjoint gradient, GTH, the Kemeny convention, finiteness, the capture curve, the KKT
residual, the union bound and the success rate (the three last are the survivors the
issue named).  A mutant whose original line is no longer found fails the test: the sample
is then out of date with the code, not silently skipped.
"""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pytest
from meetingtime.bench.mutation import build_tree

SAMPLE = [
    ("linsolve/sparse.py", "x[self._D] = c[self._D] + self._K_DO @ xO\n        self.stats.sol"
     "ve_seconds", "x[self._D] = c[self._D] - self._K_DO @ xO\n        self.stats.solve_seconds",
     ["tests/test_contracts.py::"
     "test_every_solve_of_an_integer_right_hand_side_is_the_solve_of_its_float_copy"]),
    ("linsolve/stein.py", "Y = Y - self.T @ Y @ self.S.T + self.F * Y",
     "Y = Y - self.T @ Y @ self.S.T - self.F * Y",
     ["tests/test_contracts.py::test_the_deflated_stein_operator_is_the_stein_operator_plus_"
      "its_deflation"]),
    ("meeting.py", "    G = _lam_q_xt(Lam, P_e, Xt)\n",
     "    G = -_lam_q_xt(Lam, P_e, Xt)\n", ["tests/test_gradients.py"]),
    ("reduction.py", "A[:k, k] /= d", "A[:k, k] *= d", ["tests/test_accuracy.py"]),
    ("meeting.py", 'return K if convention == "paper" else K - 1.0',
     'return K if convention == "paper" else K + 1.0', ["tests/test_chains_graphs.py",
                                                         "tests/test_paper_results.py"]),
    ("finiteness.py", "infinite[d, d] |= ~can_meet[d, d]", "infinite[d, d] &= ~can_meet[d, d]",
     ["tests/test_meeting_methods.py", "tests/test_chains_graphs.py"]),
    ("simulation.py", "caught += float(np.trace(X))", "caught = float(np.trace(X))",
     ["tests/test_contracts.py::test_the_capture_curve_sums_to_the_meeting_time"]),
    ("problem.py", "return max(best, max(self.feasibility(x).values()))", "return best",
     ["tests/test_certificates.py"]),
    ("relaxations/bounds/_common.py", "for t in range(T + 1)))", "for t in range(T)))",
     ["tests/test_certificates.py"]),
    ("bench/metrics.py", '"success_pct": 100 * g["success"].mean()',
     '"success_pct": 100 * g["found"].mean()', ["tests/test_certificates.py"]),
]


@pytest.fixture(scope="module")
def tree(tmp_path_factory) -> Path:
    return build_tree(tmp_path_factory.mktemp("mutation-sample"), "chains")


@pytest.mark.parametrize("path, original, mutant, tests", SAMPLE,
                         ids=[f"{p}:{o.strip()[:30]}" for p, o, _, _ in SAMPLE])
def test_the_suite_kills_the_sampled_mutant(tree, path, original, mutant, tests):
    source = tree / "meetingtime" / path
    text = source.read_text()
    assert text.count(original) == 1, f"the sampled line is no longer in {path}: update SAMPLE"
    source.write_text(text.replace(original, mutant))
    try:
        env = {**os.environ, "PYTHONPATH": str(tree)}
        r = subprocess.run([sys.executable, "-m", "pytest", "-x", "-q", "-p", "no:cacheprovider",
                            "--hypothesis-seed=0", *tests], cwd=tree, env=env,
                           capture_output=True, text=True, timeout=600)
    finally:
        source.write_text(text)
    assert r.returncode == 1, f"the mutant survived (pytest exit {r.returncode}):\n" \
                              f"{r.stdout[-1500:]}{r.stderr[-1500:]}"
    assert "failed" in r.stdout


def test_a_mutants_diff_shows_its_changed_lines_and_a_changed_default(tmp_path):
    """The report's change column: the lines a mutant changed against its original,
    a default changed in the signature included (the function's own name is not a
    change)."""
    from meetingtime.bench.mutation import diffs

    (tmp_path / "mutants" / "pkg").mkdir(parents=True)
    (tmp_path / "mutants" / "pkg" / "mod.py").write_text(
        "def x_f__mutmut_orig(a, b=100):\n    return a + b\n\n"
        "def x_f__mutmut_1(a, b=101):\n    return a + b\n\n"
        "def x_f__mutmut_2(a, b=100):\n    return a - b\n")
    got = diffs(tmp_path, ["pkg.mod.x_f__mutmut_1", "pkg.mod.x_f__mutmut_2"])
    assert got == {"pkg.mod.x_f__mutmut_1": "- def f(a, b=100):\n+ def f(a, b=101):",
                   "pkg.mod.x_f__mutmut_2": "- return a + b\n+ return a - b"}


def test_a_run_stopped_at_its_limit_is_scored_on_the_mutants_it_checked():
    import numpy as np
    from meetingtime.bench.mutation import score

    assert score({"killed": 8, "survived": 2}) == 0.8
    assert score({"killed": 8, "survived": 2, "not checked": 90}) == 0.8
    assert score({"killed": 8, "survived": 2, "not checked": 5}, equivalent=2) == 1.0
    assert np.isnan(score({"not checked": 5})) and score({"survived": 1}, equivalent=1) == 1.0
