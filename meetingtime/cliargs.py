"""Checked values for the command line: argparse ``type`` functions shared by every
subcommand, so that a bad value is one line naming the option and what is expected (exit
code 2, argparse's own), before any work starts."""

from __future__ import annotations

import argparse
import math

__all__ = ["int_list", "nonnegative_int", "positive_float", "positive_int",
           "positive_seconds"]


def positive_int(text: str) -> int:
    """Counts (starts, jobs, workers): an integer >= 1."""
    try:
        value = int(text)
    except ValueError:
        value = 0
    if value < 1:
        raise argparse.ArgumentTypeError(f"expected a positive integer, not {text!r}")
    return value


def nonnegative_int(text: str) -> int:
    """An integer >= 0."""
    try:
        value = int(text)
    except ValueError:
        value = -1
    if value < 0:
        raise argparse.ArgumentTypeError(f"expected an integer >= 0, not {text!r}")
    return value


def _positive(text: str, expected: str) -> float:
    try:
        value = float(text)
    except ValueError:
        value = math.nan
    if not (value > 0 and math.isfinite(value)):
        raise argparse.ArgumentTypeError(f"expected {expected}, not {text!r}")
    return value


def positive_float(text: str) -> float:
    """A finite number > 0 (tolerances)."""
    return _positive(text, "a finite number > 0")


def positive_seconds(text: str) -> float:
    """``--time-limit``: a finite number of seconds > 0."""
    return _positive(text, "seconds > 0")


def int_list(text: str) -> tuple[int, ...]:
    """Comma-separated integers (``--seeds 0,1,2``)."""
    try:
        values = tuple(int(v) for v in text.split(","))
    except ValueError:
        values = ()
    if not values:
        raise argparse.ArgumentTypeError(f"expected comma-separated integers, not {text!r}")
    return values
