"""``accuracy``: stationary distributions and first-passage times, entrywise, against a
50-digit referee (:mod:`bench.accuracy`), for the core's methods and the peers PyDTMC,
QuantEcon (stationary distributions only) and deeptime; chains of the families of
:data:`bench.accuracy.CHAIN_FAMILIES`, nearly decomposable ones coupled by ``1e-8`` and
``1e-12``.  A run succeeds when its largest entrywise relative error is at most
``1e-10``."""

from . import Instance, Suite

_CHAINS = ("decomposable:10:0:1e-8", "decomposable:20:1:1e-8", "decomposable:40:2:1e-8",
           "decomposable:20:3:1e-12", "dense:20:0", "sparse:30:0", "reversible:20:0",
           "periodic:20:0")

SUITE = Suite(
    name="accuracy",
    kind="accuracy",
    instances=tuple(Instance(c.replace(":", "-"), c, "", pursuer="") for c in _CHAINS),
    methods=("meetingtime", "meetingtime/fundamental", "meetingtime/meeting", "lapack",
             "pydtmc", "quantecon", "deeptime"),
    description="entrywise accuracy of stationary distributions and hitting times",
)
