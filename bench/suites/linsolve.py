"""``linsolve``: the core's meeting-time evaluation methods (``dense``, ``sparse``,
``krylov``, ``auto``) on grids 3 x 3 .. 30 x 30 (RW pursuer and evader) and on a lazy tour
against the RW evader on rings (a nonreversible, nearly periodic pursuer)."""

from . import Instance, Suite

SUITE = Suite(
    name="linsolve",
    kind="linsolve",
    instances=(*(Instance(f"grid{k}x{k}", f"grid:{k}x{k}") for k in (3, 5, 8, 10, 15, 20, 30)),
               *(Instance(f"ring{n}-tour", f"ring:{n}", "rw", pursuer="tour")
                 for n in (16, 64, 400))),
    methods=("dense", "sparse", "krylov", "auto"),
    description="evaluation methods of the core across sizes",
)
