"""Fuzzing the doors: generated inputs against the public functions and the CLI's parsers.

Each *target* takes one generated input (hypothesis strategies: malformed matrices and
distributions, graph specifications and files, option values) and must either answer
correctly or raise the package's own error (a :class:`meetingtime.MeetingTimeError`, or
argparse's exit 2 for the CLI).  A run counts, over ``inputs`` generated inputs:

* ``uncaught``: an exception that is not the package's own (a traceback a user would see);
* ``hangs``: an input that takes longer than ``HANG_SECONDS``;
* ``accepted_invalid``: an answer that is wrong for what was accepted (a chain whose rows do
  not sum to one, a stationary distribution that is not stationary, meeting times below
  one, an adjacency without its self-loops, ...).

The goal is zero of each.  Inputs are drawn by hypothesis with a fixed seed (phase
``generate`` only: no shrinking, no example database), so a run is reproducible.
"""

from __future__ import annotations

import signal
import tempfile
import traceback
from pathlib import Path

import numpy as np

__all__ = ["HANG_SECONDS", "TARGETS", "fuzz"]

HANG_SECONDS = 20.0


class _Hang(Exception):
    pass


def _alarm(_signum, _frame):
    raise _Hang


# --- strategies -------------------------------------------------------------------------

def _floats(lo: float, hi: float):
    """Floats in ``[lo, hi]``, with NaN and the infinities mixed in."""
    from hypothesis import strategies as st

    return st.one_of(st.floats(lo, hi), st.sampled_from([np.nan, np.inf, -np.inf, 0.0, 1.0]))


def _matrices():
    from hypothesis import strategies as st
    from hypothesis.extra import numpy as hnp

    n = st.integers(0, 7)
    shapes = st.one_of(n.map(lambda k: (k, k)), hnp.array_shapes(min_dims=0, max_dims=3,
                                                                  max_side=5))
    floats = _floats(-2, 2)
    dtypes = st.sampled_from([np.float64, np.float32, np.int64, np.bool_, np.complex128])

    def build(shape, dtype, data, mode):
        a = np.resize(np.asarray(data, dtype=float), shape) if shape else np.asarray(1.0)
        square = a.ndim == 2 and a.size and a.shape[0] == a.shape[1]
        if mode == "stochastic" and square:
            a = np.abs(np.nan_to_num(a, nan=0.5, posinf=1, neginf=1)) + 1e-3
            a = a / a.sum(axis=1, keepdims=True)
        elif mode == "sparse01" and square:
            a = (np.nan_to_num(a) > 0.5).astype(float) + np.eye(a.shape[0])
            a = a / a.sum(axis=1, keepdims=True)
        with np.errstate(all="ignore"):
            return a.astype(dtype)

    return st.builds(build, shapes, dtypes, st.lists(floats, min_size=1, max_size=64),
                     st.sampled_from(["raw", "stochastic", "stochastic", "sparse01"]))


def _random_chain(n: int, seed: int, density: float) -> np.ndarray:
    """A chain on ``n`` states with about ``density`` of its entries positive (reducible,
    periodic and absorbing ones among them)."""
    rng = np.random.default_rng(seed)
    W = rng.random((n, n)) * (rng.random((n, n)) < density)
    W[W.sum(axis=1) == 0, 0] = 1.0
    return W / W.sum(axis=1, keepdims=True)


def _chain_of(n):
    from hypothesis import strategies as st

    return st.builds(_random_chain, st.just(n), st.integers(0, 2**32 - 1), st.floats(0.1, 1))


def _chains():
    """Mostly chains, some arbitrary arrays."""
    from hypothesis import strategies as st

    chains = st.integers(1, 9).flatmap(_chain_of)
    return st.one_of(chains, chains, _matrices())


def _pairs():
    """Mostly two chains on the same node count (sparse ones too, where pairs may never
    meet), some arbitrary arrays."""
    from hypothesis import strategies as st

    same = st.integers(1, 8).flatmap(lambda n: st.tuples(_chain_of(n), _chain_of(n)))
    return st.one_of(same, same, same, st.tuples(_matrices(), _matrices()))


def _specs():
    from hypothesis import strategies as st

    ints = st.integers(-3, 40).map(str)
    floats = _floats(-1, 2).map(repr)
    parts = st.one_of(ints, floats, st.text(max_size=4))
    kinds = st.sampled_from(["ring", "complete", "grid", "rgg", "er", "map", "foo", ""])
    joined = st.builds(lambda k, xs, sep: k + ":" + sep.join(xs), kinds,
                       st.lists(parts, max_size=3), st.sampled_from([":", "x", ","]))
    return st.one_of(joined, st.text(max_size=20))


def _graph_files():
    from hypothesis import strategies as st

    lines = st.lists(st.text(alphabet="0123456789 -x#.,\t", max_size=12), max_size=8)
    return st.tuples(st.sampled_from([".txt", ".csv", ".npy", ".graphml", ".gml", ".edges"]),
                     lines)


def _distributions():
    from hypothesis import strategies as st

    vectors = st.lists(_floats(-1, 2), max_size=8)
    return st.tuples(st.one_of(st.sampled_from(["uniform", "evader", "", "foo", "u"]),
                               st.text(max_size=8)), vectors, st.sampled_from([".npy",
                                                                                 ".csv", ""]))


def _argvs():
    from hypothesis import strategies as st

    options = {
        "evaluate": ["--graph", "--pursuer", "--evader", "--pi-p", "--pi-e", "--method"],
        "design": ["--graph", "--evader", "--pi-p", "--starts", "--tol", "--time-limit",
                   "--seed", "--method", "--qp-solver", "--hops", "--workers"],
        "bound": ["--graph", "--evader", "--method", "--time-limit", "--starts", "--pi-p"],
    }
    values = st.one_of(st.sampled_from(["ring:5", "ring:4", "complete:4", "grid:2x2", "rw",
                                        "uniform", "evader", "0", "-1", "1", "2", "nan",
                                        "inf", "1e-3", "abc", "", "daqp", "dense", "sqp",
                                        "union", "entropy", "identity"]),
                       st.text(max_size=6))
    pair = st.tuples(st.sampled_from(sorted({o for v in options.values() for o in v})), values)
    return st.tuples(st.sampled_from(sorted(options)), st.lists(pair, max_size=4))


# --- targets: call, then check what was accepted -----------------------------------------

def _chain(P):
    import meetingtime as mt

    V = mt.validate_chain(P)
    problems = []
    if V.dtype != np.float64 or V.ndim != 2 or V.shape[0] != V.shape[1]:
        problems.append(f"returned {V.dtype} of shape {V.shape}")
    elif np.isnan(V).any() or (V < -1e-9).any():
        problems.append("accepted NaN or a negative entry")
    elif np.abs(V.sum(axis=1) - 1).max() > 1e-12:
        problems.append(f"rows off by {np.abs(V.sum(axis=1) - 1).max():.2e} after rescaling")
    return problems


def _stationary(P):
    import meetingtime as mt

    pi = mt.stationary_distribution(P)
    V = mt.validate_chain(P)
    if not (np.all(pi >= 0) and abs(pi.sum() - 1) < 1e-9 and
            np.abs(pi @ V - pi).max() < 1e-8):
        return ["returned a vector that is not a stationary distribution"]
    return []


def _hitting(P):
    import meetingtime as mt

    H = mt.hitting_times(P)
    fin = np.isfinite(H)
    if (H[fin] < 1 - 1e-9).any() or np.isnan(H).any():
        return ["a first-passage time below 1, or NaN"]
    return []


def _meeting(pair):
    import meetingtime as mt

    P_p, P_e = pair
    M = mt.meeting_times(P_p, P_e)
    finite = mt.finite_pairs(mt.validate_chain(P_p), mt.validate_chain(P_e))
    if np.isnan(M).any() or (M[np.isfinite(M)] < 1 - 1e-9).any():
        return ["a meeting time below 1, or NaN"]
    if not np.array_equal(np.isfinite(M), finite):
        return ["inf where finiteness (Theorem 1) says finite, or the reverse"]
    return []


def _adjacency_ok(A) -> list[str]:
    if A.dtype != bool or A.ndim != 2 or A.shape[0] != A.shape[1] or not A.size:
        return [f"an adjacency of dtype {A.dtype}, shape {A.shape}"]
    if not np.diag(A).all():
        return ["an adjacency without its self-loops"]
    return []


def _spec(spec):
    from meetingtime.graphs import parse_graph

    if any(spec.startswith(k) for k in ("rgg:", "er:", "ring:", "complete:", "grid:")):
        digits = [int(x) for x in spec.replace("x", ":").split(":")[1:] if x.isdigit()]
        if any(d > 30 for d in digits):  # a large graph is an answer, not a fuzz finding
            return []
    return _adjacency_ok(parse_graph(spec))


def _graph_file(case, folder: Path):
    from meetingtime.graphs import parse_graph

    suffix, lines = case
    path = folder / f"g{suffix}"
    text = "\n".join(lines)
    if suffix == ".npy":
        try:
            np.save(path, np.asarray(np.loadtxt(lines, ndmin=2) if lines else []))
        except ValueError:
            path.write_bytes(text.encode())
    else:
        path.write_text(text)
    return _adjacency_ok(parse_graph(str(path)))


def _distribution(case, folder: Path):
    from meetingtime.io import load_distribution

    spec, vector, suffix = case
    n = 4
    if suffix:
        spec = str(folder / f"pi{suffix}")
        if suffix == ".npy":
            np.save(spec, np.asarray(vector, dtype=float))
        else:
            Path(spec).write_text(",".join(map(str, vector)))
    v = load_distribution(spec, n, evader_pi=np.full(n, 0.25))
    if v.shape != (n,) or (v < -1e-8).any() or abs(v.sum() - 1) > 1e-6:
        return ["accepted a vector that is not a distribution on 4 nodes"]
    return []


def _cli(case):
    from meetingtime.cli import main

    command, pairs = case
    argv = [command] + [x for p in pairs for x in p]
    if command != "evaluate":
        argv += ["--time-limit", "5"] if "--time-limit" not in argv else []
        argv += ["--starts", "1"] if "--starts" not in argv else []
        argv += ["--json"]
    import meetingtime as mt

    try:
        code = main(argv)
    except SystemExit as exc:  # argparse: a usage error is exit 2
        code = exc.code
    if code == 2:  # refused: a one-line error, counted as the package's own
        raise mt.InvalidOptionError(f"exit 2 for {argv}")
    return [] if code == 0 else [f"exit code {code}"]


TARGETS = {
    "validate_chain": (_matrices, _chain),
    "stationary_distribution": (_chains, _stationary),
    "hitting_times": (_chains, _hitting),
    "meeting_times": (_pairs, _meeting),
    "parse_graph": (_specs, _spec),
    "graph_files": (_graph_files, _graph_file),
    "load_distribution": (_distributions, _distribution),
    "cli": (_argvs, _cli),
}


def fuzz(target: str, inputs: int, seed: int = 0) -> dict:
    """Feed ``inputs`` generated inputs to ``target``; the counts of the module docstring,
    with the first findings of each kind."""
    import contextlib
    import io
    import warnings

    from hypothesis import HealthCheck, Phase, given, settings
    from hypothesis import seed as hseed

    import meetingtime as mt

    strategy, check = TARGETS[target]
    counts = {"inputs": 0, "uncaught": 0, "hangs": 0, "accepted_invalid": 0, "refused": 0}
    findings: list[str] = []
    folder = Path(tempfile.mkdtemp(prefix="fuzz-"))
    needs_folder = target in ("graph_files", "load_distribution")

    @hseed(seed)
    @settings(max_examples=inputs, phases=[Phase.generate], database=None, deadline=None,
              suppress_health_check=list(HealthCheck))
    @given(strategy())
    def one(case):
        counts["inputs"] += 1
        old = signal.signal(signal.SIGALRM, _alarm)
        signal.setitimer(signal.ITIMER_REAL, HANG_SECONDS)
        try:
            with warnings.catch_warnings(), contextlib.redirect_stdout(io.StringIO()), \
                    contextlib.redirect_stderr(io.StringIO()):
                warnings.simplefilter("ignore")
                problems = check(case, folder) if needs_folder else check(case)
            if problems:
                counts["accepted_invalid"] += 1
                findings.append(f"accepted: {problems[0]}: {case!r}"[:300])
        except mt.MeetingTimeError:
            counts["refused"] += 1
        except _Hang:
            counts["hangs"] += 1
            findings.append(f"hang > {HANG_SECONDS:g} s: {case!r}"[:300])
        except Exception as exc:
            counts["uncaught"] += 1
            where = traceback.extract_tb(exc.__traceback__)[-1]
            findings.append(f"{type(exc).__name__} at {Path(where.filename).name}:"
                            f"{where.lineno}: {exc}: {case!r}"[:300])
        finally:
            signal.setitimer(signal.ITIMER_REAL, 0)
            signal.signal(signal.SIGALRM, old)

    one()
    return {**counts, "findings": findings[:20]}
