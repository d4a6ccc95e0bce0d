"""Cutoffs of a basin-hopping search: when a hop's local solve is stopped early.

A cutoff is a tuple of tiers; a tier ``(gap, kkt[, ...])`` stops a local solve whose
objective is still ``gap`` (relative) above the incumbent while its KKT residual is below
``kkt``.  These helpers check, format, parse and scale cutoffs once, for the search
(:mod:`meetingtime.solvers.hopping`), relinking (:mod:`meetingtime.solvers.relink`) and the
CLI alike.
"""

from __future__ import annotations

import numpy as np

from meetingtime import InvalidOptionError

from .sqp import normal_tier

__all__ = ["CUTOFF_SCOPES", "check_cutoff", "cutoff_thresholds", "cutoff_tiers", "format_cutoff",
           "parse_cutoff"]

CUTOFF_SCOPES = ("all", "polish")  # which local solves a cutoff cuts (``check_cutoff``)


def check_cutoff(cutoff) -> tuple | None:
    """``cutoff`` of :func:`basin_hopping` normalised (``None``: none): ``(δ, κ)`` floats,
    or ``(δ, κ, "polish")`` to cut the solves of the polishes (``intensify``) only, not
    the outer hops (``(δ, κ, "all")`` is ``(δ, κ)``); several *tiers*
    ``((δ_1, κ_1), (δ_2, κ_2), ...)`` (with ``"polish"`` last for the polishes only) cut
    a solve at its first iterate that any tier cuts (module docstring), one tier is
    written ``(δ, κ)``; a *trend tier* ``(δ, κ, c)`` cuts where the objective, less ``c``
    times its largest decrease of the last three iterations, is still above
    ``(1 + δ)`` times the incumbent's (:func:`solvers.sqp.check_cutoff`; ``κ = inf``: at
    any residual).  Raise :class:`meetingtime.InvalidOptionError` unless every ``δ >= 0``
    and ``c >= 0`` are finite and every ``κ > 0`` (finite unless ``c > 0``)."""
    if cutoff is None:
        return None
    scope = "all"
    try:
        values = tuple(cutoff)
        if values and isinstance(values[-1], str):
            values, scope = values[:-1], values[-1]
        pairs = values if values and all(np.ndim(v) == 1 for v in values) else (values,)
        tiers = tuple(normal_tier(t) for t in pairs)  # (κ and c checked as the SQP does)
        ok = bool(tiers) and scope in CUTOFF_SCOPES and all(
            t is not None and np.isfinite(t[0]) and t[0] >= 0 for t in tiers)
    except (TypeError, ValueError):
        ok = False
    if not ok:
        raise InvalidOptionError("hop cutoff must be (delta, kappa) with finite delta >= 0 "
                                 "and kappa > 0, e.g. (0.01, 1e-3), or (delta, kappa, "
                                 "'polish') for the polishes' solves only, or tiers "
                                 "((delta_1, kappa_1), (delta_2, kappa_2)[, 'polish']), a "
                                 "tier may be a trend tier (delta, kappa, c) with a finite "
                                 "c >= 0 (kappa = inf allowed), "
                                 f"not {cutoff!r}")
    body = tiers[0] if len(tiers) == 1 else tiers
    return body if scope == "all" else (*body, scope)


def cutoff_tiers(cutoff) -> tuple[tuple[tuple[float, ...], ...], str]:
    """``(tiers, scope)`` of a cutoff (:func:`check_cutoff`): the ``(δ, κ[, c])`` tiers and
    ``"all"`` or ``"polish"``; ``((), "all")`` for ``None``."""
    c = check_cutoff(cutoff)
    if c is None:
        return (), "all"
    scope = c[-1] if isinstance(c[-1], str) else "all"
    body = c[:-1] if isinstance(c[-1], str) else c
    return (body if np.ndim(body[0]) == 1 else (tuple(body),)), scope


def format_cutoff(cutoff, sep: str = ",") -> str:
    """A cutoff written out as :func:`parse_cutoff` reads it: ``"0,0.001"``,
    ``"0,0.001,polish"``, tiers joined by ``;`` (``"0.0002,0.001;0,1e-05"``; a trend tier
    ``"0,inf,5"``); ``""`` for ``None``."""
    tiers, scope = cutoff_tiers(cutoff)
    text = ";".join(sep.join(f"{v:g}" for v in t) for t in tiers)
    return text + (f"{sep}{scope}" if tiers and scope != "all" else "")


def parse_cutoff(text: str, sep: str = ",") -> tuple:
    """A cutoff written out, ``"DELTA,KAPPA"`` or ``"DELTA,KAPPA,polish"`` (``sep``
    between the fields), tiers joined by ``;`` (``"2e-4,1e-3;0,1e-5"``), a trend tier
    ``"DELTA,KAPPA,C"`` (``"0,inf,5"``), as
    :func:`check_cutoff` returns it; raise :class:`meetingtime.InvalidOptionError` for
    anything else."""
    fields = [[v.strip().strip("'\"") for v in tier.split(sep)] for tier in text.split(";")]
    scope = [fields[-1].pop()] if fields[-1][-1] in CUTOFF_SCOPES else []
    try:
        tiers = [tuple(float(v) for v in tier) for tier in fields]
        if any(len(t) not in (2, 3) for t in tiers):
            raise ValueError
    except ValueError:
        raise InvalidOptionError(f"not a cutoff (delta{sep}kappa[{sep}c][;delta{sep}kappa"
                                 f"[{sep}c]...][{sep}polish]): {text!r}") from None
    return check_cutoff((*tiers, *scope))


def cutoff_thresholds(tiers, f_inc: float) -> tuple:
    """The SQP cutoff (:func:`solvers.sqp.solve`) of hop-cutoff ``tiers`` with the
    incumbent ``f_inc``: ``(F_max, κ)`` with ``F_max = (1 + δ) f_inc`` (``(F_max, κ, c)``
    for a trend tier), one per tier (a tuple of them for several)."""
    pairs = tuple((f_inc * (1 + t[0]), *t[1:]) for t in tiers)
    return pairs[0] if len(pairs) == 1 else pairs
