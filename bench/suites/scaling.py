"""``scaling``: grids 4 x 4 .. 20 x 20 and random geometric graphs n = 25 .. 400, against
the RW and the maximum-entropy evaders (``pi_p = pi_e``).

The random geometric graphs are seeded (``rgg:N:R:SEED``) with a radius ``1.6 sqrt(log n /
n)`` rounded to two digits, above the connectivity threshold; their adjacency is part of the
instance name's spec, so every machine builds the same graph.
"""

import math

from . import Instance, Suite

SIDES = (4, 5, 6, 8, 10, 15, 20)
RGG_N = (25, 50, 100, 200, 400)
EVADERS = ("rw", "entropy")


def _rgg(n: int) -> str:
    return f"rgg:{n}:{round(1.6 * math.sqrt(math.log(n) / n), 2)}:1"


SUITE = Suite(
    name="scaling",
    kind="design",
    instances=(*(Instance(f"grid{k}x{k}-{e}", f"grid:{k}x{k}", e) for k in SIDES
                 for e in EVADERS),
               *(Instance(f"rgg{n}-{e}", _rgg(n), e) for n in RGG_N for e in EVADERS)),
    methods=("sqp/daqp", "sqp/piqp", "slsqp", "ipopt"),
    description="grids 4x4..20x20 and random geometric graphs n = 25..400 (RW, max-entropy)",
)
