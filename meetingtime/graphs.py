"""Graphs as boolean adjacency matrices with self-loops.

A graph on ``n`` nodes is an ``(n, n)`` boolean array ``A`` with ``A[i, j]`` true when
an agent at ``i`` may move to ``j`` in one step.  As in the paper (§IV), every node
has a self-loop: an agent may stay put.  Generators build on :mod:`networkx`.
"""

from __future__ import annotations

import re
from dataclasses import dataclass
from pathlib import Path

import networkx as nx
import numpy as np
import scipy.sparse as sp
from scipy.sparse.csgraph import connected_components

from .errors import GraphError

__all__ = [
    "EXAMPLE_MAP",
    "MapGraph",
    "as_adjacency",
    "complete",
    "erdos_renyi",
    "from_networkx",
    "grid",
    "is_strongly_connected",
    "parse_graph",
    "random_geometric",
    "read_map",
    "ring",
    "to_networkx",
]


def _with_loops(A: np.ndarray) -> np.ndarray:
    A = np.asarray(A, dtype=bool).copy()
    np.fill_diagonal(A, True)
    return A


def as_adjacency(A, *, self_loops: bool = True) -> np.ndarray:
    """Validate and return a boolean adjacency matrix.

    Parameters
    ----------
    A : array_like, scipy.sparse matrix or networkx graph
        Square matrix (nonzero entries are edges), or a networkx ``Graph``/``DiGraph``
        (nodes in their insertion order, :func:`from_networkx`; an undirected edge is
        both directions).
    self_loops : bool
        Add the self-loops the paper assumes (default).

    Raises
    ------
    GraphError
        If ``A`` is not a square 2-D matrix of finite numbers, or is empty.
    """
    if isinstance(A, nx.Graph):
        return from_networkx(A, self_loops=self_loops)
    if sp.issparse(A):
        A = A.toarray()
    try:
        arr = np.asarray(A)
    except Exception as exc:  # pragma: no cover - exotic inputs
        raise GraphError(f"adjacency is not array-like: {exc}") from exc
    if arr.ndim != 2 or arr.shape[0] != arr.shape[1]:
        raise GraphError(f"adjacency must be a square 2-D matrix, got shape {arr.shape}")
    if arr.shape[0] == 0:
        raise GraphError("adjacency has no nodes")
    if arr.dtype != bool:
        if not np.issubdtype(arr.dtype, np.number):
            raise GraphError(f"adjacency must be numeric or boolean, got dtype {arr.dtype}")
        if not np.all(np.isfinite(arr)):
            i, j = np.argwhere(~np.isfinite(arr))[0]
            raise GraphError(f"adjacency entry ({i}, {j}) is not finite")
        arr = arr != 0
    return _with_loops(arr) if self_loops else arr.copy()


def ring(n: int) -> np.ndarray:
    """Undirected cycle on ``n >= 3`` nodes (``n = 1, 2`` give a path) with self-loops."""
    _check_n(n, 1)
    return from_networkx(nx.cycle_graph(n))


def complete(n: int) -> np.ndarray:
    """Complete graph on ``n`` nodes with self-loops."""
    _check_n(n, 1)
    return np.ones((n, n), dtype=bool)


def grid(rows: int, cols: int) -> np.ndarray:
    """4-neighbour ``rows x cols`` grid with self-loops; node ``r * cols + c``."""
    _check_n(rows, 1)
    _check_n(cols, 1)
    G = nx.grid_2d_graph(rows, cols)
    order = [(r, c) for r in range(rows) for c in range(cols)]
    return from_networkx(G, nodelist=order)


def random_geometric(
    n: int, radius: float | None = None, *, seed: int, ensure_connected: bool = True
) -> np.ndarray:
    """Random geometric graph on the unit square (``networkx.random_geometric_graph``).

    Parameters
    ----------
    n : int
        Number of nodes.
    radius : float, optional
        Connection radius; default ``sqrt(2 log n / n)``, above the connectivity threshold.
    seed : int
        Explicit seed.
    ensure_connected : bool
        If true, redraw with seeds ``seed, seed + 1, ...`` (at most 100 draws) until
        the graph is connected; the seed used is stored in no global state, so the same
        arguments always give the same graph.
    """
    _check_n(n, 1)
    if radius is None:
        radius = float(np.sqrt(2.0 * np.log(max(n, 2)) / n))
    if not radius > 0:
        raise GraphError(f"radius must be positive, got {radius}")
    for k in range(100 if ensure_connected else 1):
        G = nx.random_geometric_graph(n, radius, seed=seed + k)
        if not ensure_connected or nx.is_connected(G):
            return from_networkx(G, nodelist=range(n))
    raise GraphError(
        f"no connected random geometric graph with n={n}, radius={radius} in 100 draws"
    )


def erdos_renyi(n: int, p: float, *, seed: int, ensure_connected: bool = True) -> np.ndarray:
    """Erdős–Rényi graph G(n, p) (``networkx.gnp_random_graph``), redrawn as in
    :func:`random_geometric` until connected when ``ensure_connected``."""
    _check_n(n, 1)
    if not 0 <= p <= 1:
        raise GraphError(f"edge probability must be in [0, 1], got {p}")
    for k in range(100 if ensure_connected else 1):
        G = nx.gnp_random_graph(n, p, seed=seed + k)
        if not ensure_connected or nx.is_connected(G):
            return from_networkx(G, nodelist=range(n))
    raise GraphError(f"no connected G({n}, {p}) in 100 draws")


def from_networkx(G: nx.Graph, nodelist=None, *, self_loops: bool = True) -> np.ndarray:
    """Adjacency of a networkx (di)graph, with self-loops added by default."""
    A = nx.to_numpy_array(G, nodelist=nodelist, weight=None, dtype=float) != 0
    if A.shape[0] == 0:
        raise GraphError("graph has no nodes")
    return _with_loops(A) if self_loops else A


def to_networkx(A, *, P=None, self_loops: bool = True) -> nx.DiGraph:
    """A :class:`networkx.DiGraph` of the adjacency ``A``; with ``P`` given, edges carry
    ``weight = P[i, j]``.  Self-loops are dropped when ``self_loops`` is false."""
    A = as_adjacency(A, self_loops=False)
    G = nx.DiGraph()
    G.add_nodes_from(range(A.shape[0]))
    for i, j in zip(*np.nonzero(A), strict=True):
        if i == j and not self_loops:
            continue
        if P is None:
            G.add_edge(int(i), int(j))
        else:
            G.add_edge(int(i), int(j), weight=float(P[i, j]))
    return G


def is_strongly_connected(A) -> bool:
    """True when the directed graph of ``A`` is strongly connected."""
    A = sp.csr_array(as_adjacency(A, self_loops=False))
    n_comp, _ = connected_components(A, directed=True, connection="strong")
    return n_comp == 1


def parse_graph(spec: str) -> np.ndarray:
    """Build a graph from a short specification.

    ``ring:N``, ``complete:N``, ``grid:RxC``, ``rgg:N[:RADIUS[:SEED]]``,
    ``er:N:P[:SEED]``, ``map:IMAGE[:8]`` (an occupancy grid, :func:`read_map`; 4-connected
    unless ``:8``), or a file: ``.npy`` or ``.csv`` (adjacency matrix), ``.graphml`` or
    ``.gml`` (networkx; nodes in file order), or a text edge list (one ``i j`` pair of
    integer node labels per line, ``#`` comments; undirected).

    Raises
    ------
    GraphError
        Naming the spec, the file or the line that cannot be read, and what is expected.
    """
    spec = spec.strip()
    m = re.fullmatch(r"(ring|complete):(\d+)", spec)
    if m:
        return ring(int(m[2])) if m[1] == "ring" else complete(int(m[2]))
    m = re.fullmatch(r"grid:(\d+)x(\d+)", spec)
    if m:
        return grid(int(m[1]), int(m[2]))
    m = re.fullmatch(r"rgg:(\d+)(?::([0-9.eE+-]+))?(?::(\d+))?", spec)
    if m:
        return random_geometric(int(m[1]), float(m[2]) if m[2] else None, seed=int(m[3] or 0))
    m = re.fullmatch(r"er:(\d+):([0-9.eE+-]+)(?::(\d+))?", spec)
    if m:
        return erdos_renyi(int(m[1]), float(m[2]), seed=int(m[3] or 0))
    m = re.fullmatch(r"map:(.+?)(?::([48]))?", spec)
    if m:
        return read_map(m[1], connectivity=int(m[2] or 4)).adjacency
    path = Path(spec)
    if path.is_file():
        return _read_graph_file(path)
    if path.suffix or "/" in spec:
        raise GraphError(f"graph file {spec!r} does not exist")
    raise GraphError(
        f"cannot read graph {spec!r}: expected ring:N, complete:N, grid:RxC, rgg:N[:R[:SEED]], "
        "er:N:P[:SEED], map:IMAGE[:8], a .npy/.csv adjacency matrix, a .graphml/.gml file or "
        "an edge list"
    )


def _read_graph_file(path: Path) -> np.ndarray:
    """An adjacency matrix (``.npy``, ``.csv``) or an edge list (any other suffix)."""
    if path.suffix in (".graphml", ".gml"):
        read = nx.read_graphml if path.suffix == ".graphml" else nx.read_gml
        try:
            G = read(path)
        except Exception as exc:  # networkx raises many types for a malformed file
            raise GraphError(f"graph file {str(path)!r} is not valid {path.suffix[1:]}: "
                             f"{exc}") from None
        return from_networkx(G)
    if path.suffix in (".npy", ".csv"):
        try:
            A = np.load(path, allow_pickle=False) if path.suffix == ".npy" \
                else np.loadtxt(path, delimiter=",", ndmin=2)
        except (OSError, ValueError) as exc:
            raise GraphError(f"graph file {str(path)!r} is not a numeric {path.suffix} "
                             f"adjacency matrix: {exc}") from None
        return as_adjacency(A)
    edges = []
    for k, line in enumerate(path.read_text().splitlines(), start=1):
        fields = line.split("#", 1)[0].split()
        if not fields:
            continue
        if len(fields) != 2 or not all(re.fullmatch(r"-?\d+", f) for f in fields):
            raise GraphError(f"graph file {str(path)!r}, line {k}: expected two integer node "
                             f"labels 'i j', got {line.strip()!r}")
        edges.append((int(fields[0]), int(fields[1])))
    if not edges:
        raise GraphError(f"graph file {str(path)!r} has no edges")
    G = nx.Graph(edges)
    return from_networkx(G, nodelist=sorted(G.nodes))


def _check_n(n: int, low: int) -> None:
    if not isinstance(n, int | np.integer) or n < low:
        raise GraphError(f"size must be an integer >= {low}, got {n!r}")


@dataclass(frozen=True)
class MapGraph:
    """The graph of an occupancy-grid map: one node per free cell.

    Attributes
    ----------
    adjacency : ndarray
        Boolean adjacency with self-loops, nodes in row-major order of the free cells.
    cells : ndarray
        ``(n, 2)`` integer ``(row, col)`` of each node's cell in the image.
    positions : ndarray
        ``(n, 2)`` drawing positions ``(col, -row)`` (as :func:`grid` numbers its nodes).
    free : ndarray
        The boolean image of free cells.
    connectivity : int
        4 or 8.
    """

    adjacency: np.ndarray
    cells: np.ndarray
    positions: np.ndarray
    free: np.ndarray
    connectivity: int


EXAMPLE_MAP = Path(__file__).parent / "data" / "office.pgm"


def read_map(image, *, connectivity: int = 4, threshold: float = 0.5) -> MapGraph:
    """The graph of an occupancy-grid image (PGM or PNG), the usual start of a
    surveillance problem.

    A pixel is a free cell when its grey level is at least ``threshold`` of the full
    scale (white free, black obstacle, as in ROS's map_server); obstacles are removed.
    Free cells are joined to their 4 neighbours, or 8 with ``connectivity=8``, where a
    diagonal step needs both cells it passes to be free (no cutting a wall's corner).
    ``EXAMPLE_MAP`` is a small office floor.

    Raises
    ------
    GraphError
        If the file cannot be read as an image, ``connectivity`` is not 4 or 8, or no cell
        is free.
    """
    if connectivity not in (4, 8):
        raise GraphError(f"map connectivity is 4 or 8, not {connectivity!r}")
    from PIL import Image, UnidentifiedImageError

    path = Path(image)
    if not path.is_file():
        raise GraphError(f"map file {str(image)!r} does not exist")
    try:
        with Image.open(path) as im:
            grey = np.asarray(im.convert("L"), dtype=float) / 255.0
    except (UnidentifiedImageError, OSError, ValueError) as exc:
        raise GraphError(f"map file {str(image)!r} is not a PGM/PNG image: {exc}") from None
    free = grey >= threshold
    cells = np.argwhere(free)
    if cells.size == 0:
        raise GraphError(f"map {str(image)!r} has no free cell (grey level >= {threshold})")
    index = -np.ones(free.shape, dtype=int)
    index[free] = np.arange(len(cells))
    A = np.zeros((len(cells), len(cells)), dtype=bool)
    steps = [(0, 1), (1, 0)] + ([(1, 1), (1, -1)] if connectivity == 8 else [])
    rows, cols = free.shape
    for k, (r, c) in enumerate(cells):
        for dr, dc in steps:
            r2, c2 = r + dr, c + dc
            if not (0 <= r2 < rows and 0 <= c2 < cols and free[r2, c2]):
                continue
            if dr and dc and not (free[r + dr, c] and free[r, c + dc]):
                continue
            A[k, index[r2, c2]] = A[index[r2, c2], k] = True
    positions = np.column_stack([cells[:, 1], -cells[:, 0]]).astype(float)
    return MapGraph(_with_loops(A), cells, positions, free, connectivity)
