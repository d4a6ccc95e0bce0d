r"""``meetingtime bench fields``: the direction fields of chains, as cycles on the graph.

For each chain of ``--chains`` (CSV or ``.npy`` files, pursuers of ``--graph`` against
``--evader``): its objective, recomputed by the core evaluator (``problem.verify``), and
its direction field (each node's most likely successor,
:func:`solvers.relink.direction_field`) read as a map of the nodes into themselves
(:func:`solvers.relink.field_cycles`): the lengths of its cycles, the nodes on no cycle
(trees that lead into one) and the nodes that are no node's successor.  A field with no
node off its cycles is a permutation: the chain mostly runs around a cover of the graph by
cycles.  ``differs`` counts the nodes whose successor differs from the first chain's
(``pairwise``: from each chain's, in order), and with ``--patterns NAME`` the report adds,
per chain, the nodes whose successor differs from that of each chain of the start library
``NAME`` (:mod:`solvers.patterns`).
Nothing is solved: the command reads and evaluates only.
"""

from __future__ import annotations

import argparse
import re
from datetime import UTC, datetime
from pathlib import Path

from meetingtime import InvalidOptionError

from ._report import commit, invocation, machine, write_csv

__all__ = ["field_rows", "write_report"]

KEYS = ["chain", "objective", "feasible", "cycles", "off", "sources", "differs", "pairwise",
        "library"]


def field_rows(graph: str, evader: str, chains: list[str],
               patterns: str | None = None) -> list[dict]:
    """One row per chain (module docstring); ``library`` is ``label:d;label:d``."""
    from meetingtime.solvers.patterns import pattern_starts
    from meetingtime.solvers.problems import build_problem
    from meetingtime.solvers.relink import direction_field, field_cycles

    from meetingtime.io import read_array

    if not chains:
        raise InvalidOptionError("--chains: give at least one chain")
    prob = build_problem(graph, evader)
    library = [(label, direction_field(prob.to_matrix(x)))
               for label, x in pattern_starts(prob, patterns)] if patterns else []
    rows, fields = [], []
    for path in chains:
        P = read_array(path)  # (a clear error for a missing or malformed file)
        if P.shape != (prob.n, prob.n):
            raise InvalidOptionError(f"{path}: not a chain of {graph} ({prob.n} x {prob.n}), "
                                     f"but {P.shape}")
        v = prob.verify(P)
        field = direction_field(P)
        fields.append(field)
        c = field_cycles(P)
        rows.append({"chain": str(path), "objective": v.objective, "feasible": v.feasible,
                     "cycles": " ".join(map(str, c["cycles"])), "off": c["off"],
                     "sources": c["sources"], "differs": int((field != fields[0]).sum()),
                     "library": ";".join(f"{label}:{int((field != f).sum())}"
                                         for label, f in library)})
    for r, f in zip(rows, fields, strict=True):
        r["pairwise"] = " ".join(str(int((f != g).sum())) for g in fields)
    return rows


def write_report(rows: list[dict], out: Path, header: str = "") -> None:
    """``fields.csv`` and ``fields.md`` in ``out``."""
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    write_csv(rows, out / "fields.csv", KEYS)
    labels = [t.rsplit(":", 1)[0] for t in (rows[0]["library"].split(";")
                                             if rows and rows[0]["library"] else [])]
    L = ["# Direction fields as cycles", ""]
    if header:
        L += [header, ""]
    L += [re.sub(r":(func|mod):", "", __doc__.split("\n\n", 1)[1].strip().replace("``", "`")),
          "",
          "| chain | F | feasible | cycles (lengths) | nodes off the cycles | sources | "
          "differs from the first | " + " | ".join(f"differs from `{la}`" for la in labels)
          + " |",
          "|---|---:|---|---|---:|---:|---:|" + "---:|" * len(labels)]
    for r in rows:
        lib = [t.rsplit(":", 1)[1] for t in r["library"].split(";")] if r["library"] else []
        L.append(f"| `{r['chain']}` | {float(r['objective']):.10f} | {r['feasible']} | "
                 f"{r['cycles']} | {r['off']} | {r['sources']} | {r['differs']} | "
                 + " | ".join(lib) + (" |" if lib else ""))
    if len(rows) > 1:
        L += ["", "Nodes whose successor differs, pairwise (chains numbered in the order "
              "above):", "", "| | " + " | ".join(f"#{i + 1}" for i in range(len(rows))) + " |",
              "|---|" + "---:|" * len(rows)]
        L += [f"| #{i + 1} `{Path(r['chain']).name}` | " + " | ".join(r["pairwise"].split())
              + " |" for i, r in enumerate(rows)]
    (out / "fields.md").write_text("\n".join(L).replace("|  |", "|") + "\n")


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--graph", default="grid:20x20")
    p.add_argument("--evader", default="rw")
    p.add_argument("--chains", required=True, help="comma-separated chains (CSV or .npy)")
    p.add_argument("--patterns", default=None,
                   help="a start library (annuli, folded) to compare each field with")
    p.add_argument("--out", type=Path, default=Path("bench/results"))


def _run(args) -> int:
    chains = [s for s in args.chains.split(",") if s]
    rows = field_rows(args.graph, args.evader, chains, args.patterns)
    header = (f"Generated by `{invocation('fields') or 'field_rows(...)'}` on "
              f"{datetime.now(UTC):%Y-%m-%d %H:%M} UTC, commit `{commit()}`.\n"
              f"Machine: {machine()}; {args.graph} vs the {args.evader} evader.")
    write_report(rows, args.out, header)
    for r in rows:
        print(f"{r['chain']}: F = {float(r['objective']):.10f}, cycles {r['cycles'] or '-'}, "
              f"{r['off']} off, {r['sources']} sources, {r['differs']} differ from the first")
    print(f"report: {args.out / 'fields.md'}")
    return 0
