"""The model-set file format: a TOML file naming several plants (plants.py: the robot as it really
is, against the planning model), used to plan robustly (--model-set), to certify a plan on every
model and to run executions on every plant. docs/adding-a-robot.md ("Plants and model sets").

    description = "..."                 # optional
    payload_link = "payload"            # optional: the URDF link that is the payload (payload_scale)
    [[plants]]
    name = "payload +20 %"              # required, unique
    payload_scale = 1.2
    [[plants]]
    name = "friction +30 %"
    friction_scale = 1.3

A model set is found (find_model_set) as a file path; else as NAME or NAME.toml in the planning
robot's folder (beside robot.toml); else as model-sets/NAME.toml on the search path
(locations.py). A robot's own model set is `plants.toml` in its folder (robot_model_set).
Every problem is one PlantFileError line naming the file and the field, e.g.
`FILE: plants[2].payload_scale = -1: must be a positive number` (plants[0] is the first
[[plants]] table)."""

import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from .. import locations
from ..errors import PlantFileError, one_line
from ..tomlfile import load_toml
from .plants import AddedMass, PlantSpec, _Links, plant_robot, plants, show
from .robot import Robot

__all__ = ["ModelSet", "load_model_set", "find_model_set", "robot_model_set", "parse_model_set", "plants",
           "PlantSpec", "AddedMass"]

OWN_FILE = "plants.toml"   # a robot's own model set, beside its robot.toml
TOP_KEYS = ("description", "payload_link", "plants")
PLANT_KEYS = ("name", "description", "robot", "payload_scale", "added_mass", "link_mass_scale", "friction_scale",
              "viscous_scale", "coulomb_scale", "rotor_inertia_scale")
ADDED_KEYS = ("frame", "mass", "com", "inertia")
PER_JOINT = ("friction_scale", "viscous_scale", "coulomb_scale", "rotor_inertia_scale")


@dataclass
class ModelSet:
    """The plants of a model-set file, in file order; iterable as PlantSpec."""
    source: Path
    plants: list
    description: str = ""
    payload_link: str | None = None
    robot: str = field(default="")   # the planning robot it was loaded for

    def __iter__(self):
        return iter(self.plants)

    def __len__(self):
        return len(self.plants)

    @property
    def names(self) -> list:
        return [p.name for p in self.plants]


def _err(loc: str, val, why: str):
    return PlantFileError(f"{loc} = {show(val)}: {why}")


def _keys(table: dict, known, loc: str):
    for key in table:
        if key not in known:
            raise PlantFileError(f"{loc}{'.' if not loc.endswith(': ') else ''}{one_line(key)}: unknown field "
                                 f"(known fields: {', '.join(known)})")


def _is_number(v) -> bool:
    return not isinstance(v, bool) and isinstance(v, (int, float)) and math.isfinite(v)


def _scale(val, loc: str) -> float:
    if not _is_number(val) or val <= 0:
        raise _err(loc, val, "must be a positive number")
    return float(val)


def _text(val, loc: str) -> str:
    if not isinstance(val, str):
        raise _err(loc, val, "must be a string")
    return val


def _per_joint(val, loc: str, robot: Robot):
    """One positive factor for every joint, or a list of them, one per joint."""
    if isinstance(val, list):
        if len(val) != robot.nq:
            raise _err(loc, val, f"must be one positive number or a list of {robot.nq}, one per joint "
                                 f"({', '.join(robot.joint_names)})")
        return tuple(_scale(v, f"{loc}[{j}]") for j, v in enumerate(val))
    if not _is_number(val) or val <= 0:
        raise _err(loc, val, f"must be a positive number or a list of {robot.nq} positive numbers, one per joint")
    return float(val)


def _link_scales(val, loc: str):
    """One positive factor for every link, or a table link = factor."""
    if isinstance(val, dict):
        if not val:
            raise _err(loc, val, "must be a positive number or a table link = factor, not an empty table")
        return {k: _scale(v, f"{loc}.{k}") for k, v in val.items()}
    if not _is_number(val) or val <= 0:
        raise _err(loc, val, "must be a positive number or a table link = factor")
    return float(val)


def _numbers(val, loc: str, lengths, what: str) -> list:
    if not isinstance(val, list) or len(val) not in lengths or not all(_is_number(v) for v in val):
        raise _err(loc, val, f"must be {what}")
    return [float(v) for v in val]


def _added_one(table, loc: str) -> AddedMass:
    if not isinstance(table, dict):
        raise _err(loc, table, "must be a table { frame = ..., mass = ..., com = [x, y, z], inertia = [...] }")
    _keys(table, ADDED_KEYS, loc)
    for key in ("frame", "mass"):
        if key not in table:
            raise PlantFileError(f"{loc}.{key}: missing field (an added mass needs frame and mass)")
    frame = _text(table["frame"], f"{loc}.frame")
    mass = _scale(table["mass"], f"{loc}.mass")
    com = tuple(_numbers(table.get("com", [0, 0, 0]), f"{loc}.com", (3,), "three numbers [x, y, z] (m, in the frame)"))
    inertia = table.get("inertia", [0, 0, 0])
    vals = _numbers(inertia, f"{loc}.inertia", (3, 6),
                    "three numbers [ixx, iyy, izz] or six [ixx, ixy, ixz, iyy, iyz, izz] (kg m^2)")
    if len(vals) == 3:
        vals = [vals[0], 0.0, 0.0, vals[1], 0.0, vals[2]]
    a = AddedMass(frame, mass, com, tuple(vals))
    eig = np.linalg.eigvalsh(a.matrix())
    if eig[0] < -1e-12 * max(1.0, abs(eig[-1])):
        raise _err(f"{loc}.inertia", inertia, "is not positive semidefinite (eigenvalues "
                                             f"{', '.join(f'{e:.3g}' for e in eig)} kg m^2)")
    return a


def _added(val, loc: str) -> tuple:
    """One added mass (a table) or several (an array of tables)."""
    if isinstance(val, list):
        if not val:
            raise _err(loc, val, "must be a table or a list of tables, not an empty list")
        return tuple(_added_one(t, f"{loc}[{i}]") for i, t in enumerate(val))
    return (_added_one(val, loc),)


def _robot_field(val, loc: str, source: Path) -> str:
    """A robot folder (relative to the model-set file's folder) or a robot name."""
    val = _text(val, loc)
    if not val:
        raise _err(loc, val, "must be a robot folder or a robot name")
    near = source.parent / val
    return str(near.resolve()) if locations.is_dir(near) else val


def _plant(table, i: int, source: Path, robot: Robot, payload_link) -> PlantSpec:
    where = f"{source}: plants[{i}]"
    if not isinstance(table, dict):
        raise _err(where, table, "must be a table ([[plants]])")
    _keys(table, PLANT_KEYS, where)
    if "name" not in table:
        raise PlantFileError(f"{where}.name: missing field (every plant needs a name)")
    name = _text(table["name"], f"{where}.name")
    if not name.strip() or one_line(name) != name:
        raise _err(f"{where}.name", name, "must be a non-empty name on one line")
    kw = {}
    if "description" in table:
        kw["description"] = _text(table["description"], f"{where}.description")
    if "robot" in table:
        kw["robot"] = _robot_field(table["robot"], f"{where}.robot", source)
    if "payload_scale" in table:
        kw["payload_scale"] = _scale(table["payload_scale"], f"{where}.payload_scale")
        if payload_link is None:
            raise _err(f"{where}.payload_scale", table["payload_scale"],
                       "the file declares no payload_link (add payload_link = \"LINK\" at its top)")
    if "added_mass" in table:
        kw["added_mass"] = _added(table["added_mass"], f"{where}.added_mass")
    if "link_mass_scale" in table:
        kw["link_mass_scale"] = _link_scales(table["link_mass_scale"], f"{where}.link_mass_scale")
    if "friction_scale" in table:
        both = [k for k in ("viscous_scale", "coulomb_scale") if k in table]
        if both:
            raise PlantFileError(f"{where}.friction_scale: give friction_scale (both) or {both[0]}, not both")
    for key in PER_JOINT:
        if key in table:
            kw[key] = _per_joint(table[key], f"{where}.{key}", robot)
    return PlantSpec(name=name, payload_link=payload_link, where=where, **kw)


def _payload_link(doc: dict, source: Path, robot: Robot):
    if "payload_link" not in doc:
        return None
    link = _text(doc["payload_link"], f"{source}: payload_link")
    _Links(robot).in_joint_frame(link, f"{source}: payload_link = {show(link)}")
    return link


def parse_model_set(doc: dict, source: Path, robot: Robot) -> ModelSet:
    """A parsed model-set file, every field checked; every plant is built once (plant_robot) so
    that fields that depend on the robot (links, frames, other robot folders) are checked too."""
    _keys(doc, TOP_KEYS, f"{source}: ")
    description = _text(doc["description"], f"{source}: description") if "description" in doc else ""
    payload_link = _payload_link(doc, source, robot)
    tables = doc.get("plants")
    if tables is None or (isinstance(tables, list) and not tables):
        raise PlantFileError(f"{source}: plants: no [[plants]] table; a model set names at least one plant")
    if not isinstance(tables, list):
        raise _err(f"{source}: plants", tables, "must be an array of tables ([[plants]])")
    specs, seen = [], {}
    for i, table in enumerate(tables):
        spec = _plant(table, i, source, robot, payload_link)
        if spec.name in seen:
            raise _err(f"{spec.where}.name", spec.name, f"the name of plants[{seen[spec.name]}] already (names must be unique)")
        seen[spec.name] = i
        specs.append(spec)
    for spec in specs:
        plant_robot(robot, spec)
    return ModelSet(source=source, plants=specs, description=description, payload_link=payload_link, robot=robot.name)


def _names_here(robot: Robot) -> list:
    folder = Path(robot.folder)
    try:
        return sorted(p.stem for p in folder.glob("*.toml") if p.name != "robot.toml")
    except OSError:
        return []


def find_model_set(path_or_name, robot: Robot) -> Path:
    """The model-set file: an existing file path as given; else NAME(.toml) in the robot's folder;
    else model-sets/NAME.toml on the search path. None: the robot's own plants.toml."""
    if path_or_name is None:
        own = Path(robot.folder) / OWN_FILE
        if locations.file_kind(own) == "missing":
            raise PlantFileError(f"{own}: file not found (robot {robot.name!r} declares no model set of its own)")
        return own
    text = str(path_or_name)
    p = Path(path_or_name)
    if text and locations.file_kind(p) != "missing":
        return p
    if text and "/" not in text and "\\" not in text and text not in (".", ".."):
        here = Path(robot.folder) / (text if text.endswith(".toml") else f"{text}.toml")
        if here.name != "robot.toml" and locations.file_kind(here) != "missing":
            return here
        found = locations.find("model-sets", text)
        if found is not None:
            return found
    known = ", ".join(locations.names("model-sets")) or "none"
    raise PlantFileError(f"model set {one_line(repr(text))} not found: not a file, not a file NAME.toml in the folder "
                         f"{robot.folder} of robot {robot.name!r} ({', '.join(_names_here(robot)) or 'none'}), and "
                         f"not one of the model sets in {locations.describe('model-sets')} ({known})")


def load_model_set(path_or_name, robot: Robot) -> ModelSet:
    """The model set of a file path, a name (find_model_set) or None (the robot's own plants.toml),
    validated for the planning robot `robot`."""
    source = find_model_set(path_or_name, robot)
    doc = load_toml(source, PlantFileError)
    return parse_model_set(doc, source, robot)


def robot_model_set(robot: Robot) -> ModelSet | None:
    """The robot's own model set (plants.toml beside its robot.toml), or None when it has none."""
    own = Path(robot.folder) / OWN_FILE
    if locations.file_kind(own) == "missing":
        return None
    return load_model_set(own, robot)
