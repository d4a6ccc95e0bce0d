"""Benchmark suites: instances are plain data, methods are names.

A suite is a :class:`Suite`: a ``kind`` (``design``, ``linsolve``, ``qp``, ``accuracy``,
``fuzz`` or ``mutation``:
what a run computes, :mod:`bench.kinds`), a tuple of :class:`Instance` and the default methods. The
built-in suites live one per module in this package; a user adds one without touching the
harness, either as a module exposing ``SUITE`` (``--suite mypkg.mysuite``) or as a JSON/YAML
file (``--suite path/to/suite.json``)::

    {"name": "mine", "kind": "design",
     "methods": ["sqp/daqp", "slsqp"],
     "instances": [{"name": "ring7-rw", "graph": "ring:7", "evader": "rw"}]}

A method name is ``method`` or ``method/qp_backend`` of :func:`solvers.available_methods`
(``sqp/osqp``), an evaluation method for ``linsolve`` suites, a QP backend for ``qp``
suites, or ``package.module:function`` for a user's own method (see :mod:`bench.kinds`).
"""

from __future__ import annotations

import importlib
import json
from dataclasses import asdict, dataclass, field
from pathlib import Path

from meetingtime import MeetingTimeError

__all__ = ["SUITES", "Instance", "Suite", "SuiteError", "load_suite"]

SUITES = ("paper", "scaling", "linsolve", "qp", "accuracy", "accuracy-meeting", "fuzz",
          "mutation")
KINDS = ("design", "linsolve", "qp", "accuracy", "fuzz", "mutation")


class SuiteError(MeetingTimeError):
    """A suite that cannot be loaded or is malformed."""


@dataclass(frozen=True)
class Instance:
    """One benchmark instance.

    Attributes
    ----------
    name : str
        Unique within the suite (the store's key).
    graph : str
        A :func:`meetingtime.graphs.parse_graph` spec (``ring:5``, ``grid:3x3``, a file).
    evader : str
        Evader model (:func:`relaxations.make_evader`: ``rw``, ``entropy``, ``fast``, ...).
    pi_p : str
        ``"evader"`` (``pi_p = pi_e``, the paper's convention) or ``"uniform"``.
    pursuer : str
        ``linsolve`` suites: the pursuer model whose meeting times are evaluated.
    """

    name: str
    graph: str
    evader: str = "rw"
    pi_p: str = "evader"
    pursuer: str = "rw"

    def to_dict(self) -> dict:
        return asdict(self)


@dataclass(frozen=True)
class Suite:
    """A named set of instances of one kind, with its default methods."""

    name: str
    kind: str
    instances: tuple[Instance, ...]
    methods: tuple[str, ...]
    description: str = ""
    all_methods: tuple[str, ...] = field(default=())

    def __post_init__(self):
        if self.kind not in KINDS:
            raise SuiteError(f"suite {self.name!r}: unknown kind {self.kind!r}; use one of {KINDS}")
        names = [i.name for i in self.instances]
        dup = {n for n in names if names.count(n) > 1}
        if dup:
            raise SuiteError(f"suite {self.name!r}: duplicate instance names {sorted(dup)}")
        if not self.instances:
            raise SuiteError(f"suite {self.name!r} has no instances")

    def select(self, instances: list[str] | None) -> Suite:
        """The suite restricted to the named instances (all when ``None``)."""
        if not instances:
            return self
        known = {i.name: i for i in self.instances}
        missing = [n for n in instances if n not in known]
        if missing:
            raise SuiteError(f"suite {self.name!r} has no instance {missing}; "
                             f"it has {sorted(known)}")
        return Suite(self.name, self.kind, tuple(known[n] for n in instances), self.methods,
                     self.description, self.all_methods)


def _from_mapping(d: dict, source: str) -> Suite:
    try:
        inst = tuple(Instance(**i) for i in d["instances"])
        return Suite(d.get("name", Path(source).stem), d.get("kind", "design"), inst,
                     tuple(d.get("methods", ("sqp/daqp",))), d.get("description", ""),
                     tuple(d.get("all_methods", ())))
    except (KeyError, TypeError) as exc:
        raise SuiteError(f"malformed suite {source}: {exc}") from exc


def load_suite(spec: str) -> Suite:
    """A built-in suite by name, a module exposing ``SUITE``, or a ``.json``/``.yaml`` file."""
    path = Path(spec)
    if path.suffix in (".json", ".yaml", ".yml"):
        if not path.exists():
            raise SuiteError(f"suite file {spec} not found")
        text = path.read_text()
        try:
            if path.suffix == ".json":
                data = json.loads(text)
            else:
                import yaml

                data = yaml.safe_load(text)
        except ValueError as exc:  # json.JSONDecodeError and yaml.YAMLError's parse errors
            raise SuiteError(f"suite file {spec} is not valid {path.suffix[1:]}: {exc}") \
                from None
        except Exception as exc:  # yaml.YAMLError does not subclass ValueError
            raise SuiteError(f"suite file {spec} is not valid YAML: {exc}") from None
        if not isinstance(data, dict):
            raise SuiteError(f"suite file {spec} must hold a mapping with 'instances', not "
                             f"{type(data).__name__}")
        return _from_mapping(data, spec)
    module = f"meetingtime.bench.suites.{spec.replace('-', '_')}" if spec in SUITES else spec
    try:
        mod = importlib.import_module(module)
    except ImportError as exc:
        raise SuiteError(f"unknown suite {spec!r}: built-in suites are {SUITES}, or give a "
                         "module with SUITE or a .json/.yaml file") from exc
    suite = getattr(mod, "SUITE", None)
    if not isinstance(suite, Suite):
        raise SuiteError(f"module {module} has no SUITE (a bench.suites.Suite)")
    return suite
