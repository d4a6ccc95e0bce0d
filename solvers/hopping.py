r"""Monotonic basin hopping around any local design method (``scipy.optimize.basinhopping``).

Problem 1 has many local minima (``bench/results/basins.md``: 9, 17–18 and 32–36 distinct
minima from 20, 20 and 40 random starts on the 6 x 6, 8 x 8 and 10 x 10 grids).  Basin
hopping (Wales & Doye 1997; the monotonic variant, temperature ``T = 0``, of Leary 2000)
alternates a *perturbation* of the best local minimum found so far with a local solve from
the perturbed point, and keeps the new minimum only if it is lower.  The perturbation here
is the convex combination with a random feasible chain,

    x' = (1 - α) x* + α x_rand,          x_rand = ``problem.random_feasible(seed_k)``,

which is feasible because the constraint set of Problem 1 is convex (``P 1 = 1``,
``π_p^T P = π_p^T``, ``P >= 0`` on the edges), has every edge of the graph positive (so
every support the local method may then reach is reachable), and keeps ``1 - α`` of the
incumbent.  ``α = 1`` is independent random restarts.

The local minima of the grid problems are circulations of flow in which most nodes send
most of their mass one way (the best 6 x 6 pursuer found, 40.362064, is deterministic at 12
of its 36 nodes), and two of them may differ in a region of the graph only.  The *ball* move
(``radius = r``, :class:`BallPerturbation`) redraws the flows only near a random node ``c``
and keeps the rest of the incumbent: in flow coordinates ``F = Π_p P`` (row and column
sums ``π_p``),

    W_e = F_rand,e                      on the edges with an end within distance r of c,
    W_e = (1 - α) F*_e + α F_rand,e     elsewhere,

then Sinkhorn scaling of ``W`` to row and column sums ``π_p`` (``restore_feasibility``) gives
the feasible chain ``P' = Π_p^{-1} W'``; ``α`` (small, e.g. 0.02) keeps every edge
positive.  This is the "large neighbourhood" move of local search.  With the whole graph
as the ball it is a restart; with the empty ball (``radius=None``) it is the move above.

*Intensification* (``intensify = (α_i, p)``) searches around every new best minimum
before the hopping goes on: each time a local solve ends lower than the incumbent, an
inner monotonic hopping with weight ``α_i`` starts from that minimum and runs until ``p``
hops in a row fail to improve it; the outer hopping then continues from the lowest minimum
found.  With ``α = 1`` outside (restarts) this is iterated local search with restarts
(Lourenço, Martin & Stützle 2003): restarts find the funnel, the inner hops its floor.
On the 8 x 8 grid the near-best minima are a cluster (72.975975, 72.976366, 72.979503,
72.980916, 72.983095: within 1e-4 of each other) that restarts reach in every 240 s run
but whose lowest member they reach in 4 of 10 (``bench/results/hopping_budget.md``); from
72.979503, ``α = 0.5`` hops reach 72.975975 in 1–11 hops (12 of 12 seeds, ad hoc), where
``α = 0.1`` hops return to the same minimum (0 of 3 in 60 hops).  Measured
(``bench/results/hopping_intensify.md``, restarts with ``intensify=(0.5, 15)``, 10 runs of
240 s): the best known in 9 of 10 runs at 8 x 8 (plain restarts: 4 of 10) and 7 of 10 at
10 x 10 (6 of 10), whose misses end in a funnel the polish does not leave; with
``intensify=(0.5, 40)`` in 10 of 10 at 8 x 8 (``bench/results/hopping_intensify40.md``).
``intensify=(α_i, p, r_i)`` polishes by ball hops of radius ``r_i`` instead: the near-best
10 x 10 minima share their outer rings and differ in the interior (at 36–44 of the 100
nodes), which a ball of radius 4 redraws; restarts with ``intensify=(0.02, 15, 4)`` reach
the best known in 9 of 10 runs of 240 s (ERT 96.7 s, ``bench/results/hopping_ballpolish.md``)
against 7 of 10 for restarts (169.7 s) and for ball hopping alone (244.0 s,
``bench/results/hopping_ball4.md``, side by side; a separate run from the polish's).  At
8 x 8 the same ball polish is no better than restarts (4 of 10,
``bench/results/hopping_ballpolish8.md``): there the whole-chain polish is the one to use.
Several polishes, ``intensify=((0.02, 15, 4), (0.5, 15))``, run in turn as a variable
neighbourhood descent (Hansen & Mladenović 2001): the ball polish, then the whole-chain one,
back to the first after any that lowers the minimum, done when each in turn has failed.  It
is one configuration for both grids: 19 of 20 runs of 240 s reach the best known at 8 x 8
(ERT 141.1 s) and 16 of 20 at 10 x 10 (199.4 s, ``bench/results/hopping_vns.md``), slower
than each grid's own polish (it pays at least 30 local solves for every new best).
Its misses at 10 x 10 end at 116.253475 or 116.325865 (0.22 % and 0.28 % above the best
known): once a polish has reached such a funnel floor, only new bests are polished, and a
restart's minimum is rarely lower than the floor before its own polish (1 of 40 SQP starts
ends at or below 116.26, ``bench/results/basins.md``), so the rest of the run is spent on
restarts that are never polished (in ``bench/results/hopping_vns600.md``, 9 of 10 runs of
600 s hit; the miss kept 116.325865 from 103 s to 469 s, then ended at 116.253475).
``polish_gap = δ`` polishes also every minimum within ``δ`` (relative) above the incumbent,
once each (a minimum met before in a polish is not polished again): the polishes then start
from restarts in other funnels, too.  Measured, it does not pay at 240 s
(``bench/results/hopping_gap.md``, side by side, 10 runs each): 8 of 10 hits without a gap,
6 of 10 with ``δ = 0.01`` and 4 of 10 with ``δ = 0.02`` — the extra polishes take the time
the restarts need and mostly end on the same floor.  It is off by default.

*Cutoff* (``cutoff = (δ, κ)``): every local solve after the first stops (status
``"cutoff"``, never accepted) at its first iterate with KKT residual ``<= κ`` whose
objective is above ``(1 + δ)`` times the incumbent's (:func:`solvers.sqp.solve`'s
``cutoff``).  SQP's objective only decreases and its end game is long: from 60 random
starts per grid (``bench/results/cutoff.md``) a solve spends the last 27–38 % of its time
at residual ``<= 1e-3``, its objective there within 5.4e-5 of its minimum (median) and
within 0.82 % for every start that ends within 1 % of the best known, so ``(0.01, 1e-3)``
cuts the restarts that end in worse funnels (most of them) without cutting one that would
end in the incumbent's.  Measured side by side with the descent above
(``bench/results/hopping_cutoff.md``, 10 x 10, replicates 0–9, 240 s): 9 of 10 hits with the
cutoff (ERT 121.8 s; 136 hops per run, 61 of them cut) against 8 of 10 without (142.5 s;
123 hops) — the replicate that gains reached the best known at 207 s (at 467 s
in ``hopping_vns600.md``), the one that still misses ends at 116.253475.  A small gain, not
significant over 10 runs; off by default.  The level ``κ`` depends on the size: at 20 x 20
(``bench/results/cutoff_20x20/cutoff.md``, 4 starts) the residual is below ``1e-3`` for the
last 69 % of a solve while its objective is still up to 19 % above its minimum (median
0.9 %; above 1 % for 2 of the 4): there ``(0.01, 1e-3)`` could cut a solve that would end
at the incumbent.  ``(δ, κ, "polish")`` cuts the polishes' solves only (with
``intensify``), where the hops start near the incumbent's minimum and the cut was measured
safe enough at 20 x 20 (``(0, 1e-3)``, ``bench/results/best_known_20x20/best_known.md``);
the restarts run to their end.  Measured in ten-minute 20 x 20 calls
(``bench/results/hopping_cut_20x20/hopping.md``, replicates 0–4, two workers): restarts with
both polishes and ``(0, 1e-3, "polish")`` do 198 hops per call against 106 without the cutoff
and end lower in 4 of 5 replicates (median 481.007 against 482.390); ball hopping with every
hop cut at ``(0, 1e-3)`` does 242 hops against 81 (median of 5: 481.212; lower in 2 of the 3
replicates the uncut one ran).  None comes within 0.1 % of the best known 479.804.

*Tiers* (``cutoff = ((δ_1, κ_1), (δ_2, κ_2), ...)``) cut a solve at its first iterate that
any tier cuts: a coarse level for the hops far above the incumbent, a finer one for those
just above.  At the floor of a funnel the improvements left are smaller than the
objective's error at ``κ = 1e-3``: of 12 ball hops from the best known 20 x 20 chain
solved to the end (``bench/results/cutoff_hops_20x20/cutoff.md``, ``meetingtime bench cutoff
--from-chain``) two end at its minimum, 1.3e-5 and 5.9e-5 above it at their first iterate
with residual ``<= 1e-3``, and ``(0, 1e-3)`` cuts both, also from an incumbent 1e-5 above
the floor; ``((2e-4, 1e-3), (0, 1e-5))`` lets one of them through from there for 3 % more
time.  In ten-minute 20 x 20 searches from the annuli library it shows no gain
(``bench/results/annuli_20x20/tiers/hopping.md``, replicates 0–3 against those of
``(0, 1e-3)``, which ran on a faster day): a median end of 478.366 against 477.384, about
11 % fewer hops than ``(0, 1e-3)`` the same day; ``((1e-3, 1e-3), (1e-4, 1e-5))``, which also
runs to their end the hops that return to the incumbent's own minimum, made 107 hops in its
one replicate against 139.  Off by default.

*Trend tiers* (``(δ, inf, c)``, plan text ``0/inf/10``; :func:`solvers.sqp.cutoff_stops`)
judge the decrease instead of the residual: a solve is cut once its objective, less ``c``
times its largest decrease over the last three iterations, is above ``F_inc (1 + δ)``.
At the floor the residual a tier reads jumps by two orders between iterates while the
objective is still 1e-5 above its end; replayed on the same 112 floor hops solved to their
end (``bench/results/cutoff_trend_20x20/rules.md``, ``meetingtime bench cutoff --rules``),
``((1e-4, 1e-3), (1e-5, 1e-5))`` keeps 6 of their 8 improvements, ``(0, inf, 10)`` all 8,
for less time saved (17–44 % of the solves' time against 34–51 %).  In five-minute walks
on the floor from a ten-minute end (``bench/results/floor_20x20/walk/``, 4 replicates, same
seeds) the trend tiers end at or below the tiers in every replicate: medians 477.357531
(``(0, inf, 10)``) and 477.359273 (``(0, inf, 5)``) against 477.365835.  In ten-minute
searches from the library (``bench/results/annuli_20x20/trend/``, 3 replicates each, one slow
day) the tiers end lower in 2 of 3 (median 477.391082 against 478.712974 for
``(0, inf, 10)``): there the funnel is chosen before the floor, and three replicates do not
separate them.  A residual tier before the trend tier, ``((2e-4, 1e-3), (0, inf, 10))``,
keeps all 8 floor improvements and saves more than ``(0, inf, 10)`` alone in each of five
replayed samples (26–54 % against 17–50 %; ``1e-4/1e-3`` in front loses the tiers' two); in
five ten-minute searches from the library (``bench/results/annuli_20x20/combined/``) one
ended at 477.3519866384, a new best known in another funnel, the others at 477.358–479.902;
on a faster day (``bench/results/annuli_20x20/fast/``, about 200 hops per call against 60–87)
the same hop seed went through the same minima and on to 477.3506000768, the best known, and
the other eight seeds ended in the older funnel, 9.3e-6 to 2.8e-5 above it.

*Focused centres* (``focus = q``, :class:`BallPerturbation`): with probability ``q`` a
ball hop is centred on a node whose row the last improvement changed (by more than
``FOCUS_ROW_CHANGE`` in the 1-norm), otherwise on any node; the idea of "don't look bits"
in local search (Bentley 1992), which look again where the last move changed things.  In
five-minute floor walks (``bench/results/floor_20x20/focus/``, 8 replicates each, side by
side, the trend cutoff ``(0, inf, 10)``) focused hops are accepted more often (13 % against
8 %, many the same state converged further), but the ends do not gain: each configuration
is lower in 4 of the 8 pairs, medians 477.358946 (``q = 0.5``) against 477.358234; the one
call of 16 that reaches the best known (477.355060) is focused.  Off by default.

*The floor* (``bench/results/floor_20x20/``, 24 ball hops solved to their end from each
chain): from the best known 20 x 20 chain of the time one hop of radius 4 ended 3.0e-6
lower (477.356454; twenty minutes of hops from it then 477.355047, the best known until
ten-minute searches found 477.351987 and 477.350600 in another funnel), a solve
``(0, 1e-3)`` would have cut; from the end
of a ten-minute search (477.367776) 6 of 24 hops of radius 2 end lower (by up to 2.1e-5)
against 1 of 24 of radius 4, each solve 37 % cheaper — the small ball walks the floor.
Polishing every new best by radius-2 hops (``intensify=(0.02, 10, 2)``) from the start of a
search spends the time the library's restarts need (one ten-minute replicate, 480.066,
``bench/results/annuli_20x20/vns2/``), and radius 2 alone moves between funnels too slowly
(one replicate, 478.369, ``bench/results/annuli_20x20/ball2/``).  *Mixed radii*
(``radius=(4, 2)``, :class:`BallPerturbation`: each hop draws its radius) end no lower than
radius 4 in four ten-minute replicates (median 477.385 against 477.384,
``bench/results/annuli_20x20/mixed/``); with the tiers ``((1e-4, 1e-3), (1e-5, 1e-5))`` as well,
four replicates end lower than with ``(0, 1e-3)`` (median 477.365 against 477.385), one walking
on down the floor to 477.358775, 7.8e-6 above the best known
(``bench/results/annuli_20x20/mixtiers/``).

*Relinking* (:mod:`solvers.relink`, ``design_pursuer(..., hop_relink=f)``): the chains of
the floor of the deepest 20 x 20 funnel share one direction field and differ in a few
patches, over which the objective is additive (``bench/results/floor_20x20/relink/``); the
last share ``f`` of a call's budget moves the patches of the other runs' ends into the best
one, each solved from there (ten-minute 20 x 20 calls: no gain, the ends rarely share a
field, ``bench/results/annuli_20x20/relink/``).  With sharing, ``share_merge``
(``hop_share="merge"``) relinks a run's own incumbent into every shared minimum it adopts:
in six ten-minute 20 x 20 calls every one ends in the deepest funnel then known and one
reaches the best known minimum of the time (``bench/results/annuli_20x20/merge/``; a deeper
funnel was found later, ``bench/results/annuli_20x20/combined/`` and ``fast/``).

*Stages* (``alpha = (α_1, ..., α_L)``, :func:`staged_basin_hopping`) run basin hopping
with ``α_1``, then with ``α_2`` from the best minimum found, and so on, the budget split
evenly over the stages.  ``(1, 0.3)`` is restarts, then hopping near the best restart: on
the 8 x 8 grid the near-best minima (within 1e-4 of the best known, reached by few
restarts) are a cluster that ``α = 0.3`` moves within, while restarts rarely land on its
lowest member.  Measured (``bench/results/hopping.md``, side by side with restarts at the
same budget) it is no better: the same 4 of 20 runs reach the best known at 8 x 8, 6 of 20
against 12 at 10 x 10 — half the budget's restarts reach the cluster less often.

*Sharing* (``share``, a :class:`SharedIncumbent`): several hopping runs at once (the
workers of :func:`solvers.design_pursuer` with ``hop_share=True``) offer every verified
minimum to one store, which keeps the lowest; before each local solve after its first, a run
whose incumbent is above the store's minimum (by more than ``IMPROVE_RTOL``) solves from
that chain instead of its perturbation (record ``adopted``), accepts it as a new best and so
polishes it: the runs' independent searches become one cooperative search that keeps every
worker on the best funnel found so far (the incumbent-sharing scheme of parallel
metaheuristics, Crainic & Toulouse 2010), at the cost of their diversity.  Which hop adopts
depends on the processes' timing, so a shared run is not reproducible from its seed.
Measured in ten-minute 20 x 20 calls (``bench/results/hopping_share_20x20/hopping.md``, the
descent with its polishes cut, replicates 0–4, two workers): lower than the independent runs
in 2 of 5 replicates (480.426 against 483.371 on one), higher in 3, median 481.103 against
481.007 — no gain over five replicates; off by default.

*Library* (``library``, labelled chains, :class:`LibraryMoves`): the first outer hops solve
from the chains of a start library in turn (structured starts, :mod:`solvers.patterns`)
before any perturbation: restarts from a designed set of chains, then from random ones,
each new best polished as usual.

The local method is any of
:data:`solvers.api.METHODS` (``sqp``, ``slsqp``, ``ipopt``, ...), so the peers get the same
globalisation.  A local result is accepted only if it claims convergence *and* passes the
independent feasibility check (``problem.verify``); its objective is the core evaluator's.

The stepping, acceptance and bookkeeping are SciPy's (``basinhopping`` with a custom
``take_step`` and a custom local minimiser); this module only supplies the chain
perturbation, the time limit and the record of every hop.
"""

from __future__ import annotations

import time

import numpy as np
import scipy.optimize as so

from meetingtime import InvalidOptionError, PursuerProblem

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
    (``bench/results/annuli_20x20/folded/escape/``).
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
        the patch an improvement changed (``bench/results/floor_20x20/relink/``: floor
        minima differ in patches of 20–90 nodes).  A change below that everywhere (the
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
