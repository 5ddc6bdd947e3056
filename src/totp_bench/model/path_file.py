"""The path file format: a TOML file with a table [path] whose 'type' is a tool path (stadium,
polyline or circle: geometry.py, tracked by IK as a path.CartesianPath from the seed
'q_seed_deg', optionally with 'ik_fixed_joint') or 'joint-waypoints' (a path.SplinePath through
'waypoints_deg', held against the joint limits). See docs/adding-a-robot.md for the fields and
units. Path files are found by name on the search path (locations.py). Every problem is a
PathError naming the file and the field at fault."""

from pathlib import Path as FsPath

import numpy as np

from .. import locations
from ..errors import PathError
from ..tomlfile import load_toml
from .geometry import check_keys, circle_from_table, polyline_from_table, stadium_from_table
from .path import CartesianPath, JointPath, SplinePath

PATH_TYPES = ("stadium", "polyline", "circle", "joint-waypoints")
WAYPOINT_KEYS = ("type", "name", "description", "waypoints_deg")
LIMIT_SAMPLES = 2001  # s samples at which a joint-space spline is held against the joint limits


def _path_table(path_file: FsPath) -> dict:
    doc = load_toml(path_file, PathError)
    table = doc.get("path")
    if not isinstance(table, dict):
        raise PathError(f"{path_file}: missing table [path]")
    return table


def _degrees(value, where: str, key: str, shape: str) -> np.ndarray:
    """A list (of lists) of finite numbers in degrees, returned in radians."""
    try:
        arr = np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        raise PathError(f"{where}: field '{key}' must be {shape} (degrees), got {value!r}") from None
    if not np.all(np.isfinite(arr)):
        raise PathError(f"{where}: field '{key}' must hold finite numbers (degrees)")
    return np.radians(arr)


def _seed(table: dict, where: str, robot) -> np.ndarray:
    if "q_seed_deg" not in table:
        raise PathError(f"{where}: missing field 'q_seed_deg' (IK seed at s = 0, degrees)")
    q0 = _degrees(table["q_seed_deg"], where, "q_seed_deg", f"a list of {robot.nq} joint angles")
    if q0.shape != (robot.nq,):
        raise PathError(f"{where}: field 'q_seed_deg' needs {robot.nq} joint angles (one per joint), got {q0.size}")
    return q0


def _fixed_joint(table: dict, where: str, robot):
    """Field 'ik_fixed_joint': a joint of a redundant arm held at its seed value, or None."""
    name = table.get("ik_fixed_joint")
    if name is None:
        return None
    if not isinstance(name, str) or name not in robot.joint_names:
        raise PathError(f"{where}: field 'ik_fixed_joint' must name a joint of {robot.name} "
                        f"({', '.join(robot.joint_names)}), got {name!r}")
    if robot.nq <= 6:
        raise PathError(f"{where}: field 'ik_fixed_joint' is for redundant arms (more than 6 joints); "
                        f"{robot.name} has {robot.nq}")
    return name


def _cartesian(path_file: FsPath, table: dict, where: str, robot, name: str) -> CartesianPath:
    make = {"stadium": stadium_from_table, "polyline": polyline_from_table, "circle": circle_from_table}[table["type"]]
    fixed = _fixed_joint(table, where, robot)
    geom = make({k: v for k, v in table.items() if k != "ik_fixed_joint"}, where)
    return CartesianPath(robot, geom, _seed(table, where, robot), name=name, source=str(path_file), fixed_joint=fixed)


def _waypoints(table: dict, where: str, robot, name: str, source="") -> SplinePath:
    check_keys(table, WAYPOINT_KEYS, where)
    if "waypoints_deg" not in table:
        raise PathError(f"{where}: missing field 'waypoints_deg'")
    W = _degrees(table["waypoints_deg"], where, "waypoints_deg", "a list of joint vectors")
    if W.ndim != 2 or W.shape[1] != robot.nq:
        raise PathError(f"{where}: field 'waypoints_deg' needs rows of {robot.nq} joint angles")
    try:
        path = SplinePath(W, name=name, source=str(source))
    except PathError as exc:
        raise PathError(f"{where}: field 'waypoints_deg': {exc}") from None
    _check_joint_limits(path, robot, where)
    return path


def _check_joint_limits(path: JointPath, robot, where: str):
    """The spline between waypoints may overshoot them: hold it against the URDF joint limits."""
    s = np.linspace(0.0, 1.0, LIMIT_SAMPLES)
    q = path.evaluate(s)[0]
    lo, hi = robot.model.lowerPositionLimit, robot.model.upperPositionLimit
    bad = (q < lo - 1e-9) | (q > hi + 1e-9)
    if bad.any():
        k, j = np.argwhere(bad)[0]
        raise PathError(f"{where}: the path leaves the limit of joint {robot.joint_names[j]} at s = {s[k]:.6f} "
                        f"(q = {q[k, j]:.4f} rad outside [{lo[j]:.4f}, {hi[j]:.4f}])")


def find_path_file(path_file) -> FsPath:
    """A path file: an existing file as given, else a path name (with or without .toml) on the
    search path (locations.py: TOTP_BENCH_HOME, then the package's data/paths)."""
    return locations.find_data_file("paths", path_file, PathError)


def load_path(path_file, robot):
    """Build a JointPath from a path file (TOML, table [path] with a 'type': stadium, polyline or
    joint-waypoints; see docs/adding-a-robot.md). Every problem is a PathError naming the file and
    the field, or the s where the path leaves the workspace or a joint limit."""
    if not str(path_file).strip():
        raise PathError("the path file name is empty: give a path file (or leave --path out for the robot's default)")
    path_file = find_path_file(path_file)
    table = _path_table(path_file)
    where = f"{path_file} [path]"
    kind = table.get("type")
    name = table.get("name", path_file.stem)
    if not isinstance(name, str):
        raise PathError(f"{where}: field 'name' must be a string, got {name!r}")
    if kind in ("stadium", "polyline", "circle"):
        return _cartesian(path_file, table, where, robot, name)
    if kind == "joint-waypoints":
        return _waypoints(table, where, robot, name, path_file)
    raise PathError(f"{where}: field 'type' must be one of {', '.join(PATH_TYPES)}, got {kind!r}")
