"""Chains and arrays on disk, and chain models by name.

A chain file is ``.npy`` (NumPy's binary format) or ``.csv`` (comma-separated, written with
``%.17g`` so that every entry reads back exactly).  A chain *model* is a name resolved to a
function of the adjacency matrix: the core's ``rw`` (the paper's equal-neighbour random
walk) and ``identity`` (the stationary agent), and every model registered under the entry
point group ``meetingtime.models`` (the evader models of :mod:`meetingtime.relaxations`).
"""

from __future__ import annotations

import os
from collections.abc import Callable
from importlib.metadata import entry_points
from pathlib import Path

import numpy as np

from .chains import check_distribution, random_walk, validate_chain
from .errors import DimensionMismatchError, InvalidOptionError, UnknownMethodError

__all__ = ["CHAIN_SUFFIXES", "DISTRIBUTION_SPECS", "chain_path", "core_models",
           "load_distribution", "load_model", "read_array", "save_chain", "writable_path"]

DISTRIBUTION_SPECS = "'uniform', 'evader' or a .npy/.csv vector"


def core_models() -> dict[str, Callable[[np.ndarray], np.ndarray]]:
    """Models the core provides: the paper's random walk and the stationary agent."""
    return {"rw": random_walk, "identity": lambda A: np.eye(A.shape[0])}


def _registered_models() -> dict[str, Callable]:
    models = core_models()
    for ep in entry_points(group="meetingtime.models"):
        if ep.name not in models:
            models[ep.name] = ep  # loaded lazily
    return models


CHAIN_SUFFIXES = (".npy", ".csv")


def chain_path(spec: str | Path) -> Path:
    """``spec`` as the path of a chain file :func:`save_chain` writes and
    :func:`load_model` reads back: it must end in ``.npy`` or ``.csv`` (checked before a
    long run, not after it).

    Raises
    ------
    InvalidOptionError
        If the suffix is neither.
    """
    path = Path(spec)
    if path.suffix not in CHAIN_SUFFIXES:
        raise InvalidOptionError(f"a chain file must end in .npy or .csv, not {str(spec)!r}")
    return path


def save_chain(spec: str | Path, P: np.ndarray) -> Path:
    """Write the chain ``P`` to ``spec`` (``.npy``: NumPy's binary format; ``.csv``:
    comma-separated, ``%.17g``, so every entry reads back exactly and zeros as ``0``);
    :func:`load_model` reads either back.  Returns the path."""
    path = chain_path(spec)
    if path.suffix == ".csv":
        np.savetxt(path, P, delimiter=",", fmt="%.17g")
    else:
        np.save(path, P)
    return path


def read_array(spec: str | Path) -> np.ndarray:
    """The array in a ``.npy`` or ``.csv`` file (a chain :func:`save_chain` wrote, a
    distribution, ...).

    Raises
    ------
    InvalidOptionError
        If the file is missing, has another suffix, or does not hold a numeric array
        (names the file and what failed, instead of NumPy's traceback).
    """
    path = chain_path(spec)
    try:
        if path.suffix == ".npy":
            return np.asarray(np.load(path, allow_pickle=False), dtype=float)
        return np.loadtxt(path, delimiter=",", ndmin=1)
    except (OSError, ValueError, TypeError) as exc:
        raise InvalidOptionError(f"{str(spec)!r} is not a readable numeric "
                                 f"{path.suffix} array: {exc}") from None


def load_model(spec: str, adjacency: np.ndarray) -> np.ndarray:
    """A chain on ``adjacency`` from a model name or a ``.npy``/``.csv`` matrix file."""
    path = Path(spec)
    if path.suffix in CHAIN_SUFFIXES:
        if not path.is_file():
            raise InvalidOptionError(f"chain file {spec!r} does not exist")
        return validate_chain(read_array(path), adjacency, name=spec)
    models = _registered_models()
    if spec not in models:
        raise UnknownMethodError(
            f"unknown chain model {spec!r}; available: {sorted(models)} or a .npy/.csv file"
        )
    factory = models[spec]
    if hasattr(factory, "load"):
        factory = factory.load()
    return validate_chain(factory(adjacency), adjacency, name=spec)


def writable_path(spec: str | Path) -> Path:
    """``spec`` as a chain file that can be written now (suffix ``.npy``/``.csv``, an
    existing writable directory, the file itself writable if it exists): checked before a
    long run, so that its result is not lost at the end.

    Raises
    ------
    InvalidOptionError
        Naming the path and what is wrong with it.
    """
    path = chain_path(spec)
    folder = path.parent if str(path.parent) else Path(".")
    if not folder.is_dir():
        raise InvalidOptionError(f"cannot write {str(spec)!r}: the directory "
                                 f"{str(folder)!r} does not exist")
    if not os.access(folder, os.W_OK) or (path.exists() and not os.access(path, os.W_OK)):
        raise InvalidOptionError(f"cannot write {str(spec)!r}: permission denied")
    return path


def load_distribution(spec: str, n: int, *, evader_pi=None, name: str = "pi_p") -> np.ndarray:
    """A distribution on ``n`` nodes from its specification, the same in every command:
    ``"uniform"``, ``"evader"`` (``evader_pi``, the evader's stationary distribution) or a
    ``.npy``/``.csv`` vector.

    Raises
    ------
    InvalidOptionError
        For any other specification, or ``"evader"`` where there is no evader.
    DimensionMismatchError, InvalidDistributionError
        For a vector of the wrong length or not a probability vector.
    """
    if spec == "uniform":
        v = np.full(n, 1.0 / n)
    elif spec == "evader":
        if evader_pi is None:
            raise InvalidOptionError(f"{name} 'evader': there is no evader distribution here")
        v = np.asarray(evader_pi, dtype=float)
    elif Path(spec).suffix in CHAIN_SUFFIXES:
        v = read_array(spec)
    else:
        raise InvalidOptionError(f"{name} {spec!r} is not a distribution: give "
                                 f"{DISTRIBUTION_SPECS}")
    if v.shape != (n,):
        raise DimensionMismatchError(f"{name} {spec!r} has shape {v.shape}, the graph "
                                     f"{n} nodes")
    return check_distribution(v, name=name)
