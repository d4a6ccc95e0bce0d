"""A short, fixed slice of the fuzzing benchmark (``meetingtime bench run --suite fuzz`` runs
12,000 inputs), and proof that the fuzzer reports what it is there to find."""

from __future__ import annotations

import numpy as np
import pytest
from meetingtime.bench.fuzz import TARGETS, fuzz

import meetingtime as mt


@pytest.mark.parametrize("target", sorted(TARGETS))
def test_a_slice_of_generated_inputs_finds_nothing(target):
    out = fuzz(target, 40, seed=7)
    assert out["inputs"] == 40
    assert (out["uncaught"], out["hangs"], out["accepted_invalid"]) == (0, 0, 0), \
        out["findings"]


def test_the_fuzzer_reports_an_exception_that_is_not_the_packages(monkeypatch):
    def broken(P, *a, **k):
        raise TypeError("planted")

    monkeypatch.setattr(mt, "validate_chain", broken)
    out = fuzz("validate_chain", 20, seed=7)
    assert out["uncaught"] == 20 and "TypeError" in out["findings"][0]


def test_the_fuzzer_reports_an_invalid_input_accepted(monkeypatch):
    real = mt.validate_chain

    def lax(P, *a, **k):  # accepts anything square, negative entries included
        A = np.asarray(P, dtype=float)
        if A.ndim != 2 or A.shape[0] != A.shape[1] or not A.size:
            return real(P, *a, **k)
        return np.abs(A) * -1.0 if (A < 0).any() else real(P, *a, **k)

    monkeypatch.setattr(mt, "validate_chain", lax)
    out = fuzz("validate_chain", 200, seed=7)
    assert out["accepted_invalid"] > 0 and "negative" in out["findings"][0]
