"""``fuzz``: 12,000 generated inputs, 1,500 for each door of the package
(:mod:`bench.fuzz`: chain validation, stationary distributions, hitting times, meeting
times, graph specs, graph files, distribution specs, the CLI).  A run succeeds when it
finds no uncaught exception, no hang and no invalid input accepted."""

from meetingtime.bench.fuzz import TARGETS

from . import Instance, Suite

INPUTS = 1500

SUITE = Suite(
    name="fuzz",
    kind="fuzz",
    instances=tuple(Instance(t, f"{t}:{INPUTS}", "", pursuer="") for t in TARGETS),
    methods=("hypothesis",),
    description="generated inputs against the public functions and the CLI's parsers",
)
