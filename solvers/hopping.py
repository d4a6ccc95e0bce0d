r"""Monotonic basin hopping around any local design method (``scipy.optimize.basinhopping``).

Basin hopping (Wales & Doye 1997; the monotonic variant, temperature ``T = 0``, of Leary
2000) alternates a *perturbation* of the best local minimum found so far with a local solve
from the perturbed point, and keeps the new minimum only if it is lower.  The moves are
feasible because the constraint set of Problem 1 (``P 1 = 1``, ``π_p^T P = π_p^T``,
``P >= 0`` on the edges) is convex:

* the convex combination ``x' = (1 - α) x* + α x_rand`` with a random feasible chain
  (``problem.random_feasible(seed_k)``, every edge positive); ``α = 1`` is restarts;
* the *ball* move (:class:`BallPerturbation`, ``radius = r``): in flow coordinates
  ``F = Π_p P``, ``W_e = (1 - β) F*_e + β F_rand,e`` on the edges with an end within
  distance ``r`` of a random centre (``β = inner``, 1 by default: a full redraw),
  ``W_e = (1 - α) F*_e + α F_rand,e`` elsewhere, then ``W`` balanced to row and column sums
  ``π_p`` (``restore_feasibility``): the large-neighbourhood move of local search;
* chains of a start library first (:class:`LibraryMoves`, :mod:`solvers.patterns`).

*Intensification* (``intensify = (α_i, p[, r_i])``) polishes every new best minimum by an
inner hopping until ``p`` hops in a row fail (iterated local search, Lourenço, Martin &
Stützle 2003); several polishes in turn are a variable neighbourhood descent (Hansen &
Mladenović 2001).  A *cutoff* (:mod:`solvers.cutoff`) stops a hop's local solve that is
still above the incumbent once its KKT residual, or its recent decrease, says it will not
come down; *stages* (:func:`staged_basin_hopping`) run several ``α`` in turn; *sharing*
(:class:`SharedIncumbent`) lets several runs adopt the lowest verified minimum any of them
found (Crainic & Toulouse 2010), and ``share_merge`` relinks a run's own incumbent into it
(:mod:`solvers.relink`).

The local method is any of :data:`solvers.api.METHODS`, so the peers get the same
globalisation.  A local result is accepted only if it claims convergence *and* passes the
independent feasibility check (``problem.verify``); its objective is the core evaluator's.
The stepping, acceptance and bookkeeping are SciPy's (``basinhopping`` with a custom
``take_step`` and a custom local minimiser); this module supplies the perturbations, the
time limit and the record of every hop.  Which settings measured best, and which did not
pay: ``docs/search.md``.
"""

from __future__ import annotations

import time

import numpy as np
import scipy.optimize as so

from meetingtime import InvalidOptionError, PursuerProblem
from meetingtime.progress import report

from .cutoff import (
    check_cutoff,
    cutoff_thresholds,
    cutoff_tiers,
    format_cutoff,
    parse_cutoff,
)
from .relink import relink
from .result import DesignResult, restore_feasibility

__all__ = [
    "IMPROVE_RTOL",
    "BallPerturbation",
    "ChainPerturbation",
    "LibraryMoves",
    "SharedIncumbent",
    "alphas_of",
    "ball_counts",
    "basin_hopping",
    "check_cutoff",
    "check_focus",
    "check_inner",
    "check_intensify",
    "check_options",
    "check_radius",
    "cutoff_thresholds",
    "cutoff_tiers",
    "format_cutoff",
    "format_radius",
    "parse_cutoff",
    "parse_intensify",
    "polishes_of",
    "staged_basin_hopping",
]

IMPROVE_RTOL = 1e-9  # a hop's minimum replaces the incumbent only if lower by this (relative)
FOCUS_ROW_CHANGE = 0.1  # a row changed by an improvement (1-norm; ``BallPerturbation``)


class ChainPerturbation:
    """``take_step`` for ``basinhopping``: ``x -> (1 - α) x + α x_rand`` (feasible).

    The attribute is called ``alpha``, not ``stepsize``: SciPy adapts a ``stepsize``
    towards an acceptance rate of one half, which monotonic hopping never has.
    """

    def __init__(self, problem: PursuerProblem, alpha: float, rng: np.random.Generator):
        self.problem, self.alpha, self.rng = problem, float(alpha), rng

    def __call__(self, x: np.ndarray) -> np.ndarray:
        noise = self.problem.random_feasible(int(self.rng.integers(2**31 - 1)))
        return restore_feasibility(self.problem, (1 - self.alpha) * x + self.alpha * noise)


class BallPerturbation:
    """``take_step`` for ``basinhopping``: redraw the flows near a random node (see the
    module docstring); ``α`` of the random flows elsewhere.  ``radius`` is one radius, or
    a tuple of radii of which each hop draws one, uniformly (*mixed radii*: the large ball
    moves between funnels, the small one walks a funnel's floor; the draw comes first, so
    one radius makes the draws of a single-radius move).

    ``focus = q`` (*focused centres*): once :meth:`focus_on` has named the nodes the last
    improvement changed, a hop's centre is drawn from them with probability ``q``, from
    all nodes otherwise (the coin is drawn after the radius, and only while there are such
    nodes: ``q = 0``, or no improvement yet, makes the draws of the unfocused move).
    ``last`` is the last hop's ``(centre, radius, focused)``.

    ``inner = β`` (*partial redraw*): the flows within the ball become
    ``(1 - β) F + β F_rand`` instead of ``F_rand``; ``β = 1`` (the default) is the full
    redraw, with the same draws.  A full redraw of a ball in a lane field mostly leaves the
    funnel; a partial one keeps the lanes and moves their small sideways weights
    (``docs/search.md``).
    """

    def __init__(self, problem: PursuerProblem, alpha: float, radius,
                 rng: np.random.Generator, focus: float = 0.0, inner: float = 1.0):
        from scipy.sparse.csgraph import shortest_path

        self.problem, self.alpha, self.rng = problem, float(alpha), rng
        self.radius = check_radius(radius)
        if self.radius is None:
            raise InvalidOptionError("the ball move needs a radius >= 0")
        self.focus = check_focus(focus, self.radius)
        self.inner = check_inner(inner)
        self.patch = np.zeros(0, dtype=int)  # the nodes of the last improvement's change
        self.last: tuple[int, int, bool] | None = None
        # hop distances on the graph (self-loops do not shorten any path)
        self.distance = shortest_path(problem.adjacency.astype(float), unweighted=True)

    def focus_on(self, x_old: np.ndarray, x_new: np.ndarray) -> None:
        """Focus the centres on the nodes whose rows differ between the chains ``x_old``
        and ``x_new`` (edge vectors) by more than ``FOCUS_ROW_CHANGE`` in the 1-norm:
        the patch an improvement changed (floor minima differ in patches of tens of
        nodes, :mod:`solvers.relink`).  A change below that everywhere (the
        same minimum converged further) keeps the patch before it."""
        p = self.problem
        change = np.abs(p.to_matrix(x_new) - p.to_matrix(x_old)).sum(axis=1)
        patch = np.flatnonzero(change > FOCUS_ROW_CHANGE)
        if patch.size:
            self.patch = patch

    def centre(self, r: int) -> int:
        """A hop's centre (``r`` its radius, drawn before); sets :attr:`last`."""
        focused = bool(self.focus > 0 and self.patch.size
                       and self.rng.random() < self.focus)
        c = int(self.patch[self.rng.integers(self.patch.size)]) if focused \
            else int(self.rng.integers(self.problem.n))
        self.last = (c, int(r), focused)
        return c

    def __call__(self, x: np.ndarray) -> np.ndarray:
        p, pi = self.problem, self.problem.pi_p
        r = self.radius if not isinstance(self.radius, tuple) else \
            self.radius[int(self.rng.integers(len(self.radius)))]
        ball = self.distance[self.centre(r)] <= r
        F = pi[:, None] * p.to_matrix(x)
        F_rand = pi[:, None] * p.to_matrix(
            p.random_feasible(int(self.rng.integers(2**31 - 1))))
        near = (ball[:, None] | ball[None, :]) & p.adjacency
        b = self.inner
        W = np.where(near, F_rand if b == 1.0 else (1 - b) * F + b * F_rand,
                     (1 - self.alpha) * F + self.alpha * F_rand)
        # balanced to convergence (W is far from balanced near the ball)
        return restore_feasibility(p, p.from_matrix(W / pi[:, None]), iters=100_000)


class LibraryMoves:
    """``take_step`` for ``basinhopping``: the chains of a start library in turn (restarts
    from structured starts, :mod:`solvers.patterns`), then the perturbations of ``move``.

    ``current`` is the label of the chain the last step returned (``None`` for a
    perturbation); :meth:`put_back` returns it to the front of the library (a solve that
    started from the shared incumbent instead, ``share``)."""

    def __init__(self, library, move):
        self.library = [(str(label), np.asarray(x, float)) for label, x in library]
        self.move, self.current = move, None
        self._last = None

    def __call__(self, x: np.ndarray) -> np.ndarray:
        if self.library:
            self._last = self.library.pop(0)
            self.current = self._last[0]
            return self._last[1].copy()
        self._last = self.current = None
        return self.move(x)

    def put_back(self) -> None:
        if self._last is not None:
            self.library.insert(0, self._last)
            self._last = self.current = None


class SharedIncumbent:
    """The lowest verified minimum that any of several hopping runs has offered.

    ``store`` is a mapping and ``lock`` a lock that the runs share: a
    ``multiprocessing`` manager's ``dict()`` and ``Lock()`` for worker processes
    (:meth:`create`), a ``dict`` and a ``threading.Lock`` within one process.

    Parameters
    ----------
    store : mutable mapping
        Holds ``"F"`` (the objective) and ``"x"`` (the edge vector) once a minimum is offered.
    lock : lock
        Guards the compare-and-set of :meth:`offer`.
    """

    def __init__(self, store, lock):
        self.store, self.lock = store, lock

    @classmethod
    def create(cls, manager) -> SharedIncumbent:
        """An empty store held by ``manager`` (``multiprocessing.Manager()``)."""
        return cls(manager.dict(), manager.Lock())

    def objective(self) -> float:
        """The lowest objective offered (``inf`` before any)."""
        return float(self.store.get("F", np.inf))

    def chain(self) -> np.ndarray | None:
        """The edge vector of the lowest minimum offered (``None`` before any)."""
        x = self.store.get("x")
        return None if x is None else np.asarray(x, float)

    def offer(self, f: float, x: np.ndarray) -> bool:
        """Keep ``(f, x)`` if ``f`` is finite and lower than the store's; whether it was kept."""
        if not np.isfinite(f):
            return False
        with self.lock:
            if f < self.store.get("F", np.inf):
                self.store.update({"F": float(f), "x": np.asarray(x, float).copy()})
                return True
        return False


def alphas_of(alpha) -> tuple[float, ...]:
    """``alpha`` (a number or a sequence of stage weights) as a tuple of floats."""
    seq = tuple(alpha) if isinstance(alpha, list | tuple | np.ndarray) else (alpha,)
    try:
        return tuple(float(a) for a in seq)
    except (TypeError, ValueError):
        raise InvalidOptionError(f"hop alpha must be a number or a sequence of numbers, "
                                 f"not {alpha!r}") from None


def _is_radius(r) -> bool:
    """Whether ``r`` is a ball radius: ``None`` (no ball) or an integer ``>= 0``."""
    return r is None or (isinstance(r, int | np.integer) and not isinstance(r, bool) and r >= 0)


def check_radius(radius) -> int | tuple[int, ...] | None:
    """A hop radius normalised: ``None`` (the whole-chain move), an integer ``r >= 0``, or
    a tuple of at least two such radii (mixed radii, :class:`BallPerturbation`; a sequence
    of one is that radius).  Raise :class:`meetingtime.InvalidOptionError` otherwise."""
    if _is_radius(radius):
        return None if radius is None else int(radius)
    try:
        radii = tuple(radius)
    except TypeError:
        radii = ()
    if not radii or not all(r is not None and _is_radius(r) for r in radii):
        raise InvalidOptionError(f"hop radius must be an integer >= 0 (or None), or a "
                                 f"sequence of such integers (mixed radii), not {radius!r}")
    radii = tuple(int(r) for r in radii)
    return radii[0] if len(radii) == 1 else radii


def check_focus(focus, radius=0) -> float:
    """The focus of ball hops (:class:`BallPerturbation`) as a float in ``[0, 1]``; raise
    :class:`meetingtime.InvalidOptionError` otherwise, or for ``focus > 0`` without a
    ball (``radius=None``; the default checks the probability alone)."""
    try:
        q = float(focus)
        ok = not isinstance(focus, bool) and 0.0 <= q <= 1.0
    except (TypeError, ValueError):
        ok = False
    if not ok:
        raise InvalidOptionError(f"hop focus is a probability, 0 <= q <= 1, not {focus!r}")
    if q > 0 and check_radius(radius) is None:
        raise InvalidOptionError("hop focus draws the centres of ball hops: it needs a hop "
                                 "radius")
    return q


def check_inner(inner, radius=0, intensify=None) -> float:
    """The weight ``β`` of the random flows within a ball (:class:`BallPerturbation`) as a
    float in ``(0, 1]``; raise :class:`meetingtime.InvalidOptionError` otherwise, or for
    ``β < 1`` with neither a hop ``radius`` nor a ball polish in ``intensify`` (no ball to
    redraw)."""
    try:
        b = float(inner)
        ok = not isinstance(inner, bool) and 0.0 < b <= 1.0
    except (TypeError, ValueError):
        ok = False
    if not ok:
        raise InvalidOptionError(f"the inner weight of a ball hop is 0 < beta <= 1, "
                                 f"not {inner!r}")
    if b != 1.0 and radius is None and not any(r is not None
                                               for _, _, r in polishes_of(intensify)):
        raise InvalidOptionError("the inner weight of a ball hop needs a hop radius (or a "
                                 "ball polish): there is no ball to redraw")
    return b


def format_radius(radius, sep: str = "|") -> str:
    """A hop radius written out (``""`` for ``None``, ``"4"``, mixed ``"4|2"``)."""
    radius = check_radius(radius)
    if radius is None:
        return ""
    return sep.join(str(r) for r in (radius if isinstance(radius, tuple) else (radius,)))


def _check_polish(polish) -> tuple[float, int, int | None]:
    """One polish ``(α, patience[, radius])`` as ``(α, patience, radius)``."""
    try:
        a, p, *rest = polish
        a = float(a)
        r = rest[0] if rest else None
        ok = (0 < a <= 1 and float(p) == int(p) and int(p) >= 1 and not isinstance(p, bool)
              and len(rest) <= 1 and _is_radius(r))
    except (TypeError, ValueError):
        ok = False
    if not ok:
        raise InvalidOptionError("intensify must be (alpha, patience) or (alpha, patience, "
                                 "radius) with 0 < alpha <= 1, an integer patience >= 1 and "
                                 "an integer radius >= 0 (or None), or a sequence of these, "
                                 f"not {polish!r}")
    return a, int(p), None if r is None else int(r)


def _is_polish_sequence(intensify) -> bool:
    """Whether ``intensify`` is a sequence of polishes (its first entry a sequence)."""
    try:
        return len(intensify) > 0 and isinstance(intensify[0], list | tuple | np.ndarray)
    except TypeError:
        return False


def check_intensify(intensify):
    """``intensify`` normalised: ``None`` (no intensification), one polish as
    ``(α, patience, radius)`` (a pair ``(α, patience)`` has ``radius=None``, the
    whole-chain move), or several as a tuple of such triples (the polishes in turn, as a
    variable neighbourhood descent; a one-element sequence is its polish).  Raise
    :class:`meetingtime.InvalidOptionError` unless every polish has a weight in
    ``(0, 1]``, an integer patience ``>= 1`` and a radius that is ``None`` or an integer
    ``>= 0``."""
    if intensify is None:
        return None
    if _is_polish_sequence(intensify):
        out = tuple(_check_polish(q) for q in intensify)
        return out[0] if len(out) == 1 else out
    return _check_polish(intensify)


def parse_intensify(text: str, sep: str = ","):
    """``intensify`` from text: polishes ``α{sep}patience[{sep}radius]`` joined by ``+``
    (the CLI's ``0.02,15,4+0.5,15``; the bench's cells, ``sep="/"``), normalised by
    :func:`check_intensify`; a ``ValueError`` (or :class:`meetingtime.InvalidOptionError`)
    for anything else."""
    polishes = []
    for part in text.split("+"):
        a, p, *r = (v.strip() for v in part.split(sep))
        if len(r) > 1:
            raise InvalidOptionError(f"a polish has 2 or 3 values, not {part!r}")
        polishes.append((float(a), int(p), *(int(v) for v in r)))
    return check_intensify(polishes)


def polishes_of(intensify) -> tuple[tuple[float, int, int | None], ...]:
    """The polishes of ``intensify`` (:func:`check_intensify`) as a tuple of
    ``(α, patience, radius)``; empty for ``None``."""
    norm = check_intensify(intensify)
    if norm is None:
        return ()
    return norm if _is_polish_sequence(norm) else (norm,)


def check_options(hops: int, alpha, patience: int | None,
                  radius: int | None = None, intensify=None, polish_gap: float = 0.0,
                  cutoff=None, focus: float = 0.0) -> None:
    """Raise :class:`meetingtime.InvalidOptionError` for hopping options out of range."""
    check_intensify(intensify)
    check_focus(focus, radius)
    cutoff = check_cutoff(cutoff)
    if cutoff_tiers(cutoff)[1] == "polish" and not polishes_of(intensify):
        raise InvalidOptionError("hop cutoff (delta, kappa, 'polish') cuts the polishes' "
                                 "solves only: it needs an intensification (hop_intensify)")
    try:
        gap_ok = np.isfinite(float(polish_gap)) and float(polish_gap) >= 0
    except (TypeError, ValueError):
        gap_ok = False
    if not gap_ok:
        raise InvalidOptionError(f"polish gap must be a number >= 0, not {polish_gap!r}")
    check_radius(radius)
    alphas = alphas_of(alpha)
    if not alphas:
        raise InvalidOptionError("hop alpha: give at least one stage weight")
    if not all(0 < a <= 1 for a in alphas):
        raise InvalidOptionError(f"hop alpha must lie in (0, 1], not {alpha!r}")
    if hops < 0:
        raise InvalidOptionError(f"the number of hops must be >= 0, not {hops}")
    if patience is not None and patience < 1:
        raise InvalidOptionError(f"hop patience must be >= 1 (or None), not {patience}")


def ball_counts(history: list[dict], radius, focus: float = 0.0) -> dict:
    """The ball hops of a hopping ``history`` (records with a ``centre``) and those
    accepted: ``{"centred": n, "centred_accepted": a}`` with a radius, and with
    ``focus > 0`` also ``"focused"`` and ``"focused_accepted"`` (the hops centred on the
    last improvement's patch); ``{}`` without a radius."""
    def count(key: str, hops: list[dict]) -> dict:
        return {key: len(hops), f"{key}_accepted": sum(bool(h["accepted"]) for h in hops)}

    if radius is None:
        return {}
    out = count("centred", [h for h in history if "centre" in h])
    if focus > 0:
        out |= count("focused", [h for h in history if h.get("focused")])
    return out


def basin_hopping(problem: PursuerProblem, local, x0: np.ndarray, *, hops: int,
                  alpha: float = 0.8, patience: int | None = None, seed=0,
                  time_limit: float | None = None, radius: int | None = None,
                  intensify: tuple | None = None, polish_gap: float = 0.0,
                  cutoff: tuple[float, float] | None = None,
                  share: SharedIncumbent | None = None,
                  library=(), share_merge: bool = False, focus: float = 0.0,
                  inner: float = 1.0) -> DesignResult:
    """Monotonic basin hopping from ``x0`` with the local method ``local``.

    Parameters
    ----------
    local : callable
        ``local(x0, time_limit) -> DesignResult`` (one run of a design method); with
        ``cutoff``, ``local(x0, time_limit, cutoff=(F_max, κ))`` (:func:`solvers.sqp.solve`).
    hops : int
        Perturbations after the first local solve (``hops + 1`` local solves at most).
    alpha : float
        Weight of the random chain in the perturbation, ``0 < α <= 1`` (outside the ball,
        for the ball move).
    radius : int or tuple of int, optional
        ``None``: the convex combination with a random chain (:class:`ChainPerturbation`).
        ``r >= 0``: the ball move (:class:`BallPerturbation`), flows redrawn within graph
        distance ``r`` of a random node; ``(r_1, r_2, ...)``: each hop's radius drawn
        from these, uniformly (mixed radii).
    focus : float
        With a ball (``radius``): the probability ``q`` that a hop's centre is drawn from
        the nodes the last improvement changed (rows changed by more than
        ``FOCUS_ROW_CHANGE`` in the 1-norm between the incumbent and the minimum that
        replaced it), not from all nodes (:class:`BallPerturbation`); records carry
        ``centre``, ``radius`` and ``focused``.  ``0``: uniform centres (the default).
        A ball polish (``intensify`` with a radius) focuses its own hops alike.
    inner : float
        With a ball (``radius``): the weight ``0 < β <= 1`` of the random flows within
        the ball (:class:`BallPerturbation`; ``1``, the default, redraws them).  A ball
        polish's hops use it too.
    patience : int, optional
        Stop after this many hops in a row without a new best (SciPy's ``niter_success``).
    seed : int or sequence of int
        Seed of the perturbations (``numpy.random.default_rng(seed)``).
    time_limit : float, optional
        Wall-clock budget for all the local solves; the hop that exceeds it is the last.
    intensify : (float, int), (float, int, int) or a sequence of these, optional
        ``(α_i, p)`` or ``(α_i, p, r_i)``: every local minimum lower than the incumbent is
        first searched around by an inner monotonic hopping with weight ``α_i`` (the
        whole-chain move; with ``r_i`` the ball move of radius ``r_i``) until ``p`` hops in
        a row fail to improve it (module docstring), or the time is up; its
        solves are counted in the hops done, not against ``hops``.  Several polishes,
        e.g. ``((0.02, 15, 4), (0.5, 15))``, run in turn (variable neighbourhood descent,
        Hansen & Mladenović 2001): after a polish that lowers the minimum, back to the
        first; done when each in turn has failed (their records carry ``polish``, the
        index).  Inner seeds come from a stream of their own
        (``SeedSequence(seed).spawn(2)[1]``, one draw per polish run): the outer draws
        are those of the run without intensification (with ``α = 1`` the very same
        restarts).
    polish_gap : float
        With ``intensify``, also polish a local minimum that is not lower than the
        incumbent ``F`` but within ``F (1 + polish_gap)`` of it, unless it is the
        incumbent's minimum again or one met before in a polish (equal to ``1e-9``,
        relative): a minimum in a better funnel is rarely lower than the incumbent before
        its polish (module docstring).  ``0``: only new bests are polished.
    cutoff : (float, float) or (float, float, "polish"), optional
        ``(δ, κ)``: each local solve after the first is cut (status ``"cutoff"``, not
        accepted) at its first iterate with KKT residual ``<= κ`` whose objective is
        above ``F (1 + δ)``, ``F`` the incumbent's objective (an inner polish's: the
        minimum it polishes) — a solve that will not end near the incumbent stops before
        its end game (module docstring).  ``(δ, κ, "polish")``: the polishes' solves only
        (needs ``intensify``); the outer hops (restarts, with ``α = 1``) run to the end.
    share : SharedIncumbent, optional
        Shared with other runs (module docstring): every verified minimum is offered to
        it, and a local solve after the first starts from its chain instead of the
        perturbation when its objective is below the incumbent's (record ``adopted``;
        the polishes share it too).
    share_merge : bool
        With ``share``: after the solve from the shared chain, move the patches where the
        incumbent differs from that minimum into it, each solved from there
        (:func:`solvers.relink.relink`, cut like the outer hops), before offering it back
        (record ``merged``: the transplants that lowered it; their solves are not counted
        in ``nfev``; the merged result's ``extras["merge"]`` is the relinking's record).
    library : sequence of (str, ndarray), optional
        Labelled feasible edge vectors (a start library, :mod:`solvers.patterns`): the
        first outer hops solve from these in turn instead of a perturbation (record
        ``library``, the label), the later ones from the move's perturbations, whose
        random draws are then those of the run without a library.  A library chain's
        solve is a restart and is never cut (``cutoff``); the polishes do not take from
        the library.

    Returns
    -------
    DesignResult
        The local result with the lowest verified objective, with ``extras["hopping"]``:
        ``hops`` (done, inner ones included), ``accepted``, ``adopted`` (with ``share``),
        ``message``, ``seconds`` (all hops), ``nfev`` and ``ngev`` (all hops) and
        ``history``: one record per local solve (``hop``, ``objective``, ``status``,
        ``accepted``, ``best``, ``seconds`` since the start; ``inner`` true for an
        intensification's solve, ``adopted`` true for a solve from the shared chain).
    """
    check_options(hops, alpha, patience, radius, intensify, polish_gap, cutoff, focus)
    cutoff, radius, focus = check_cutoff(cutoff), check_radius(radius), \
        check_focus(focus, radius)
    beta = check_inner(inner, radius, intensify)  # (``inner`` below: a polish's result)
    polishes = polishes_of(intensify)
    # the outer hops' cutoff, and the polishes' (a polish cuts every solve after its first)
    tiers, scope = cutoff_tiers(cutoff)
    outer_cut = tiers if tiers and scope == "all" else None
    inner_cut = check_cutoff(tiers) if tiers else None
    gap = float(polish_gap)
    polished: list[float] = []  # the minima met in the polishes (and where they began)
    t0 = time.perf_counter()
    rng = np.random.default_rng(seed)
    inner_seeds = np.random.default_rng(np.random.SeedSequence(seed).spawn(2)[1])
    history: list[dict] = []
    first: list[DesignResult] = []  # the first local result
    last: list[DesignResult] = []   # the latest local result
    best: list[DesignResult] = []   # the incumbent (the last accepted one)

    def left() -> float | None:
        return None if time_limit is None else max(0.0, time_limit - (time.perf_counter() - t0))

    def verified(res: DesignResult) -> bool:
        return bool(res.success and res.verification.feasible and np.isfinite(res.objective))

    def minimizer(fun, x, *args, **kwargs):
        f_inc = best[0].objective if best else np.inf
        from_library = step.current if history else None
        # the ball's centre of this hop (a perturbation: not the first solve, no library)
        ball = step.move.last if isinstance(step.move, BallPerturbation) and history \
            and from_library is None else None
        # (a library chain is a restart, not a hop near the incumbent: never cut)
        cut = {} if outer_cut is None or not np.isfinite(f_inc) or from_library is not None \
            else {"cutoff": cutoff_thresholds(outer_cut, f_inc)}
        shared = adoptable(f_inc)
        if shared is not None:  # (a lower minimum than the incumbent: never cut)
            x, cut = shared, {}
            step.put_back()  # (a library chain not solved yet stays for the next hop)
            from_library = ball = None
        res = local(np.asarray(x, float), left(), **cut)
        ok = verified(res)
        merged = None
        if ok and share_merge and shared is not None and best and verified(best[0]):
            res = relink(problem, local, res, [best[0]], time_limit=left(),
                         cutoff=check_cutoff(outer_cut) if outer_cut else None)
            # (under "merge": "relink" is the ends' relinking of design_pursuer's
            # hop_relink, which a hop's result may not pose as)
            res.extras["merge"] = res.extras.pop("relink")
            merged = res.extras["merge"]["accepted"]
            ok = verified(res)
        if ok and share is not None:
            share.offer(res.objective, problem.from_matrix(res.P))
        first[:] = first or [res]
        report("hop", hop=len(history), objective=res.objective,
               lowest=min([res.objective, *(h["objective"] for h in history)]))
        history.append({"hop": len(history), "objective": res.objective, "status": res.status,
                        "accepted": None, "seconds": time.perf_counter() - t0,
                        "nfev": res.nfev, "ngev": res.ngev,
                        **({"adopted": True} if shared is not None else {}),
                        **({"merged": merged} if merged is not None else {}),
                        **(dict(zip(("centre", "radius", "focused"), ball, strict=True))
                           if ball is not None else {}),
                        **({"library": from_library} if from_library is not None else {})})
        if polishes and ok and (time_limit is None or left() > 0) and (
                lower(res.objective, None, f_inc, None) or near(res.objective, f_inc)):
            res = _intensify(res, f_inc)
        last[:] = [res]
        return so.OptimizeResult(x=problem.from_matrix(res.P),
                                 fun=res.objective if verified(res) else np.inf,
                                 success=verified(res), nfev=res.nfev, njev=res.ngev)

    def adoptable(f_inc: float) -> np.ndarray | None:
        """The shared chain, when its minimum is lower than the incumbent ``f_inc`` (after
        this run's first solve only); else ``None``."""
        if share is None or not np.isfinite(f_inc) or \
                not lower(share.objective(), None, f_inc, None):
            return None
        return share.chain()

    def near(f: float, f_inc: float) -> bool:
        """Whether the minimum ``f`` (not lower than the incumbent ``f_inc``) is polished
        too: within the gap, not the incumbent's minimum, not met in a polish before."""
        return bool(gap > 0 and np.isfinite(f_inc) and f <= f_inc * (1 + gap)
                    and lower(f_inc, None, f, None)
                    and not any(abs(f - g) <= IMPROVE_RTOL * abs(g) for g in polished))

    def _intensify(res: DesignResult, f_inc: float) -> DesignResult:
        """The polishes from the minimum ``res`` (a new best, or one within the gap of the
        incumbent ``f_inc``), in turn (variable neighbourhood descent: after a polish that
        improves on ``res``, back to the first; done when each in turn has failed, or the
        time is up); their records join ``history``, each ``accepted`` when it is a new
        best of the whole run and with ``best`` the run's."""
        outer = history[-1]
        glob = min(res.objective, f_inc)  # the run's best so far
        outer["accepted"], outer["best"] = lower(res.objective, None, f_inc, None), glob
        polished.append(res.objective)
        k = 0
        while k < len(polishes) and (time_limit is None or left() > 0):
            a, p, r = polishes[k]
            offset = time.perf_counter() - t0
            calls = []

            def inner_local(x_, limit, res=res, calls=calls, **cut):  # first: ``res``
                calls.append(1)
                return res if len(calls) == 1 else local(x_, limit, **cut)

            inner = basin_hopping(problem, inner_local, problem.from_matrix(res.P),
                                  hops=10**9, alpha=a, patience=p, radius=r,
                                  seed=int(inner_seeds.integers(2**63 - 1)),
                                  time_limit=left(), cutoff=inner_cut, share=share,
                                  focus=focus if r is not None else 0.0,
                                  inner=beta if r is not None else 1.0)
            for h in inner.extras["hopping"]["history"][1:]:  # ([0]: ``res``, not solved)
                new = bool(h["accepted"]) and lower(h["best"], None, glob, None)
                glob = min(glob, h["best"]) if new else glob
                if np.isfinite(h["objective"]):
                    polished.append(h["objective"])
                history.append({**h, "hop": len(history), "inner": True,
                                **({"polish": k} if len(polishes) > 1 else {}),
                                "seconds": offset + h["seconds"], "accepted": new,
                                "best": glob})
            improved = verified(inner) and lower(inner.objective, None, res.objective, None)
            if verified(inner) and inner.objective <= res.objective:
                res = inner
            k = 0 if improved and k > 0 else k + 1
        return res

    def lower(f_new, x_new, f_old, x_old):
        # a new minimum only if lower by more than rounding: the same minimum reached
        # again (equal up to 1e-13) is not a move
        if not np.isfinite(f_new):
            return False
        return bool(not np.isfinite(f_old) or f_new < f_old - IMPROVE_RTOL * abs(f_old))

    def callback(x, f, accept):
        if accept and np.isfinite(f):
            if best and focus > 0:  # (the patch this improvement changed)
                step.move.focus_on(problem.from_matrix(best[0].P),
                                   problem.from_matrix(last[0].P))
            best[:] = last
        h = history[-1]
        if not h.get("inner"):  # (an intensification's records are complete)
            h["accepted"] = bool(accept and np.isfinite(f))
            h["best"] = best[0].objective if best else np.inf
        return time_limit is not None and time.perf_counter() - t0 >= time_limit

    step = LibraryMoves(library, ChainPerturbation(problem, alpha, rng) if radius is None
                        else BallPerturbation(problem, alpha, radius, rng, focus, beta))
    out = so.basinhopping(
        lambda x: np.inf, x0, niter=hops, T=0.0,
        minimizer_kwargs={"method": minimizer}, accept_test=lower,
        take_step=step, callback=callback,
        niter_success=None if patience is None else patience - 1,
        # SciPy's Metropolis test draws from its own stream (at T = 0 its draws decide
        # nothing): the perturbations are those of ``default_rng(seed)`` alone
        rng=np.random.default_rng(np.random.SeedSequence(seed).spawn(1)[0]),
    )
    # nothing verified and converged: the first local result, as a single run would give
    res = best[0] if best else first[0]
    res.extras["hopping"] = {
        "hops": len(history) - 1, "alpha": alpha, "radius": radius, "inner": beta,
        "accepted": sum(bool(h["accepted"]) for h in history[1:]),
        "cut": sum(h["status"] == "cutoff" for h in history),
        **({"adopted": sum(bool(h.get("adopted")) for h in history)}
           if share is not None else {}),
        **({"merged": sum(h.get("merged") or 0 for h in history)} if share_merge else {}),
        **ball_counts(history, radius, focus),
        "message": " ".join(out.message), "seconds": time.perf_counter() - t0,
        "nfev": sum(h["nfev"] for h in history), "ngev": sum(h["ngev"] for h in history),
        "history": history,
    }
    return res


def staged_basin_hopping(problem: PursuerProblem, local, x0: np.ndarray, *, hops: int,
                         alpha, patience: int | None = None, seed=0,
                         time_limit: float | None = None,
                         radius: int | None = None, intensify=None,
                         polish_gap: float = 0.0, cutoff=None,
                         share: SharedIncumbent | None = None,
                         library=(), share_merge: bool = False,
                         focus: float = 0.0, inner: float = 1.0) -> DesignResult:
    """:func:`basin_hopping` in stages, one per weight of ``alpha = (α_1, ..., α_L)``.

    Stage ``s`` hops with ``α_s`` from the best minimum of the stages before it, with an
    even share of what is left of the budget (``time_limit / (L - s + 1)`` of the
    remaining seconds, ``hops // L`` hops, the last stage the rest) and the seed
    ``(*seed, s)``.  A single weight is plain :func:`basin_hopping` with ``seed``.
    ``intensify``, ``polish_gap``, ``cutoff``, ``share``, ``focus`` and ``inner`` apply in every
    stage, the ``library`` in the first.

    Returns
    -------
    DesignResult
        The lowest verified result of all stages, with ``extras["hopping"]`` as
        :func:`basin_hopping` gives it for the whole run: ``alpha`` the stage weights,
        ``hops`` and ``accepted`` (perturbations: a stage's first solve, from the incumbent,
        is not one), ``nfev``, ``ngev`` summed, ``seconds`` since the start and
        ``history`` the stages' records in turn (each with its ``stage``; ``seconds`` and
        ``best`` over the whole run).
    """
    alphas = alphas_of(alpha)
    check_options(hops, alphas, patience, radius, intensify, polish_gap, cutoff, focus)
    if len(alphas) == 1:
        return basin_hopping(problem, local, x0, hops=hops, alpha=alphas[0],
                             patience=patience, seed=seed, time_limit=time_limit,
                             radius=radius, intensify=intensify, polish_gap=polish_gap,
                             cutoff=cutoff, share=share, library=library,
                             share_merge=share_merge, focus=focus, inner=inner)
    t0 = time.perf_counter()
    base = tuple(np.atleast_1d(seed).tolist())
    best, history, x = None, [], np.asarray(x0, float)
    n_done = n_accepted = 0
    for s, a in enumerate(alphas):
        left = None if time_limit is None else \
            max(0.0, time_limit - (time.perf_counter() - t0)) / (len(alphas) - s)
        n_hops = hops // len(alphas) if s < len(alphas) - 1 else \
            hops - (len(alphas) - 1) * (hops // len(alphas))
        offset = time.perf_counter() - t0
        res = basin_hopping(problem, local, x, hops=n_hops, alpha=a, patience=patience,
                            seed=(*base, s), time_limit=left, radius=radius,
                            intensify=intensify, polish_gap=polish_gap, cutoff=cutoff,
                            share=share, library=library if s == 0 else (),
                            share_merge=share_merge, focus=focus, inner=inner)
        f_before = best.objective if best is not None else np.inf
        n_done += res.extras["hopping"]["hops"]
        n_accepted += res.extras["hopping"]["accepted"]
        for h in res.extras["hopping"]["history"]:
            history.append({**h, "stage": s, "seconds": offset + h["seconds"],
                            "best": min(f_before, h.get("best", np.inf))})
        ok = res.verification.feasible and np.isfinite(res.objective)
        if best is None or (ok and res.objective < best.objective):
            best = res
        x = problem.from_matrix(best.P)
    best.extras["hopping"] = {
        "hops": n_done, "alpha": list(alphas), "radius": radius, "inner": float(inner),
        "accepted": n_accepted,
        "cut": sum(h["status"] == "cutoff" for h in history),
        **({"adopted": sum(bool(h.get("adopted")) for h in history)}
           if share is not None else {}),
        **ball_counts(history, radius, focus),
        "message": res.extras["hopping"]["message"], "seconds": time.perf_counter() - t0,
        "nfev": sum(h["nfev"] for h in history), "ngev": sum(h["ngev"] for h in history),
        "history": history,
    }
    return best
