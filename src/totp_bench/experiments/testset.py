"""Benchmark test sets: TOML files of problem instances (`totp-bench benchmark SET`).

A set is found by name as test-sets/NAME.toml on the search path (locations.py: TOTP_BENCH_HOME,
then the package's data), or given as a file. Its layout:

    [set]
    name = "arms"                      # optional (default: the file's stem)
    description = "what the set is for"          # required: a set states its purpose
    solvers = ["reachability", "toppra"]         # optional: the solvers it is meant for (default all)
    time_limit = 60.0                  # optional: s per run (a failure counts as this; default 60)

    [defaults]                         # optional: instance fields every instance gets unless it says
    robot = "ur5"

    [[instances]]
    name = "{robot}-{path}-{torque}-{points}"    # required, unique; {field} is replaced by the value
    robot = "ur5"                      # default gsk_rb03a1
    path = ["ur5_triangle", "ur5_tilted_stadium"]  # default: the robot's default path
    torque = ["constant", "speed-dependent"]
    friction = "full"                  # full or none
    points = [100, 527, 2000]          # N (default 527)
    discretisation = "uniform"         # or selective (default; points is then its target)
    scheme = "collocation"             # or interpolation
    levels = 2000                      # M of the grid solvers' phase plane (default: theirs)
    headroom = "torque=0.1"            # plan on limits lowered by these fractions (as --headroom; default none)
    expect = "infeasible"              # optional: "solvable" (default) or "infeasible"
    infeasible_at = 0.4312             # with expect = "infeasible": the s of the first point infeasible at rest
    note = "why this instance is here"

A list value expands the instance into one instance per combination (their product, in the
order of the fields above), so one table can state a family; every expanded name must be unique.
Every problem of a file is one SetFileError naming the file, the instance (its table index and
name) and the field: `arms.toml: instances[3] "ur5-x": torque = "fast": must be one of ...`."""

import dataclasses
import itertools
import re
from dataclasses import dataclass
from pathlib import Path

from .. import locations
from ..errors import SetFileError
from ..model.robot import FRICTION_MODES, TORQUE_MODES
from ..problem.scenario import MAX_POINTS, PAPER_POINTS
from ..problem.scheme import SCHEMES
from ..tomlfile import load_toml

EXPECTS = ("solvable", "infeasible")
DISCRETISATIONS = ("selective", "uniform")
DEFAULT_TIME_LIMIT = 60.0     # s per run, as qpbenchmark's per-set time limit (10 s by default, 1000 s on Maros-Meszaros)
SET_KEYS = ("name", "description", "solvers", "time_limit")
_NAME = re.compile(r"[A-Za-z0-9][A-Za-z0-9_.+-]*")


@dataclass(frozen=True)
class Instance:
    """One problem of a test set: robot x path x torque x friction x discretisation x scheme."""
    name: str
    robot: str = "gsk_rb03a1"
    path: str | None = None
    torque: str = "speed-dependent"
    friction: str = "full"
    points: int = PAPER_POINTS
    discretisation: str = "selective"
    scheme: str = "collocation"
    levels: int | None = None
    headroom: tuple = (0.0, 0.0)       # (torque, speed) fractions the planning limits are lowered by
    expect: str = "solvable"
    infeasible_at: float | None = None
    note: str = ""



INSTANCE_KEYS = tuple(f.name for f in dataclasses.fields(Instance))   # the fields an [[instances]] table may have


@dataclass(frozen=True)
class TestSet:
    name: str
    description: str
    instances: tuple
    solvers: tuple | None = None       # the solvers the set is meant for (None: every one)
    time_limit: float = DEFAULT_TIME_LIMIT
    source: Path | None = None

    __test__ = False   # not a pytest test class

    def __len__(self):
        return len(self.instances)


def find_set_file(name) -> Path:
    """A test-set file: an existing file as given, else NAME on the search path (test-sets/NAME.toml)."""
    return locations.find_data_file("test-sets", name, SetFileError)


def set_names() -> list[str]:
    return locations.names("test-sets")


def _check_value(where: str, key: str, value):
    """The value of one instance field, checked: a SetFileError naming `where` and the field."""
    def bad(why):
        return SetFileError(f"{where}: {key} = {value!r}: {why}")
    if key in ("robot", "path", "note"):
        if not isinstance(value, str) or (key != "note" and not value.strip()):
            raise bad("must be a non-empty string" if key != "note" else "must be a string")
        return value
    choices = {"torque": TORQUE_MODES, "friction": FRICTION_MODES, "discretisation": DISCRETISATIONS,
               "scheme": SCHEMES, "expect": EXPECTS}.get(key)
    if choices is not None:
        if value not in choices:
            raise bad(f"must be one of {', '.join(choices)}")
        return value
    if key in ("points", "levels"):
        lo = 3 if key == "points" else 2
        hi = MAX_POINTS if key == "points" else 100_000
        if isinstance(value, bool) or not isinstance(value, int) or not lo <= value <= hi:
            raise bad(f"must be a whole number in [{lo}, {hi}]")
        return value
    if key == "headroom":
        from ..errors import ProblemError
        from ..problem.models import Headroom
        if not isinstance(value, str):
            raise bad('write it as --headroom takes it, e.g. "torque=0.1" or "torque=0.1,speed=0.05"')
        try:
            return tuple(Headroom.parse(value, "headroom").checked("headroom"))
        except ProblemError as exc:
            raise bad(str(exc)) from None
    if key == "infeasible_at":
        if isinstance(value, bool) or not isinstance(value, (int, float)) or not 0.0 <= value <= 1.0:
            raise bad("must be a number in [0, 1] (the path parameter s)")
        return float(value)
    raise bad("unknown field")   # pragma: no cover - keys are checked before


def _expand(table: dict, where: str) -> list[dict]:
    """The instance table as one dict per combination of its list values (module docstring)."""
    axes = [(k, table[k]) for k in INSTANCE_KEYS if isinstance(table.get(k), list)]
    for k, vals in axes:
        if k == "name":
            raise SetFileError(f"{where}: name must be one string (a template such as \"{{robot}}-{{points}}\"), "
                               "not a list")
        if not vals:
            raise SetFileError(f"{where}: {k} = []: give at least one value")
    out = []
    for combo in itertools.product(*(vals for _, vals in axes)):
        out.append({**table, **dict(zip((k for k, _ in axes), combo))})
    return out


def _name_of(template, fields: dict, where: str) -> str:
    if not isinstance(template, str) or not template.strip():
        raise SetFileError(f"{where}: name: required, a non-empty string")
    def sub(m):
        key = m.group(1)
        if key not in INSTANCE_KEYS or key == "name":
            raise SetFileError(f"{where}: name = {template!r}: {{{key}}} is not an instance field")
        value = fields.get(key)
        return "default" if value is None else str(value)
    name = re.sub(r"\{([^{}]*)\}", sub, template)
    if not _NAME.fullmatch(name):
        raise SetFileError(f"{where}: name {name!r}: use letters, digits and _ . + - only (a name is a file name "
                           "and a table key)")
    return name


def _instance(fields: dict, where: str) -> Instance:
    vals = {k: _check_value(where, k, v) for k, v in fields.items() if k != "name"}
    inst = Instance(name=fields["name"], **vals)
    if inst.expect == "infeasible" and inst.infeasible_at is None:
        raise SetFileError(f"{where}: expect = \"infeasible\" needs infeasible_at (the s of the first point "
                           "infeasible at rest)")
    if inst.expect != "infeasible" and inst.infeasible_at is not None:
        raise SetFileError(f"{where}: infeasible_at is given but expect is not \"infeasible\"")
    return inst


def parse_set(doc: dict, source: Path, fallback_name: str) -> TestSet:
    head = doc.get("set")
    if not isinstance(head, dict):
        raise SetFileError(f"{source}: no [set] table (it needs at least description = \"what the set is for\")")
    unknown = sorted(set(head) - set(SET_KEYS))
    if unknown:
        raise SetFileError(f"{source}: [set] {unknown[0]}: unknown field (use {', '.join(SET_KEYS)})")
    desc = head.get("description")
    if not isinstance(desc, str) or not desc.strip():
        raise SetFileError(f"{source}: [set] description: required, a non-empty string saying what the set is for")
    name = head.get("name", fallback_name)
    if not isinstance(name, str) or not _NAME.fullmatch(name):
        raise SetFileError(f"{source}: [set] name = {name!r}: letters, digits and _ . + - only")
    solvers = head.get("solvers")
    if solvers is not None:
        if not isinstance(solvers, list) or not solvers or not all(isinstance(s, str) for s in solvers):
            raise SetFileError(f"{source}: [set] solvers = {solvers!r}: a non-empty list of solver names")
        from ..solvers import REGISTRY
        bad = [s for s in solvers if s not in REGISTRY]
        if bad:
            raise SetFileError(f"{source}: [set] solvers: {bad[0]!r} is not a solver ({', '.join(sorted(REGISTRY))})")
        solvers = tuple(solvers)
    limit = head.get("time_limit", DEFAULT_TIME_LIMIT)
    if isinstance(limit, bool) or not isinstance(limit, (int, float)) or not limit > 0:
        raise SetFileError(f"{source}: [set] time_limit = {limit!r}: a positive number of seconds")
    defaults = doc.get("defaults", {})
    if not isinstance(defaults, dict):
        raise SetFileError(f"{source}: [defaults] must be a table")
    for k in defaults:
        if k not in INSTANCE_KEYS or k in ("name",):
            raise SetFileError(f"{source}: [defaults] {k}: unknown field (use {', '.join(INSTANCE_KEYS[1:])})")
    tables = doc.get("instances")
    if not isinstance(tables, list) or not tables:
        raise SetFileError(f"{source}: no [[instances]]: a set needs at least one instance")
    extra = sorted(set(doc) - {"set", "defaults", "instances"})
    if extra:
        raise SetFileError(f"{source}: {extra[0]}: unknown table (use [set], [defaults], [[instances]])")
    instances, seen = [], {}
    for i, table in enumerate(tables):
        where = f"{source}: instances[{i}]"
        if not isinstance(table, dict):
            raise SetFileError(f"{where}: must be a table")
        label = table.get("name")
        if isinstance(label, str):
            where = f"{where} {label!r}"
        unknown = sorted(set(table) - set(INSTANCE_KEYS))
        if unknown:
            raise SetFileError(f"{where}: {unknown[0]}: unknown field (use {', '.join(INSTANCE_KEYS)})")
        for fields in _expand({**defaults, **table}, where):
            iname = _name_of(fields.get("name"), fields, where)
            here = f"{source}: instances[{i}] {iname!r}"
            if iname in seen:
                raise SetFileError(f"{here}: the name is already used by instances[{seen[iname]}]")
            seen[iname] = i
            instances.append(_instance({**fields, "name": iname}, here))
    return TestSet(name=name, description=" ".join(desc.split()), instances=tuple(instances),
                   solvers=solvers, time_limit=float(limit), source=source)


def load_set(name) -> TestSet:
    """The test set NAME (or file), parsed and checked (module docstring)."""
    source = find_set_file(name)
    return parse_set(load_toml(source, SetFileError), source, source.stem)
