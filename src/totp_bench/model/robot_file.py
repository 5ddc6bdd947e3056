"""The robot file format: a robot folder holds `robot.toml` (the drives, validated here field by
field) and names its URDF: a file of the folder, or a file inside an installed Python
distribution (`urdf = { package = ..., file = ... }`). See docs/adding-a-robot.md for the fields
and units. Every problem is a RobotFileError naming the file and the field at fault.

A joint's torque and speed limits come from its drive table (max_speed_rpm, acceleration_curve
and continuous_curve, in its [[joints]] entry or its motor's table) or, without one, from the
URDF's <limit effort> and <limit velocity> (flat torque up to the speed limit); a file without
[[joints]] and [motors] takes every joint's limits from the URDF. Continuous URDF joints are
unbounded revolute joints (urdf_check.continuous_as_revolute)."""

import importlib.metadata
import math
from pathlib import Path, PurePosixPath

import numpy as np
import pinocchio as pin

from .. import locations
from ..errors import RobotFileError
from ..tomlfile import load_toml
from .curves import TorqueSpeedCurve
from .robot import Drive, Robot
from .urdf_check import UrdfJoint, captured_stderr, check_urdf, continuous_as_revolute


def list_robots():
    """Names of the robots on the search path (locations.py: TOTP_BENCH_HOME, then the package)."""
    return locations.names("robots")


def _resolve(name_or_path) -> Path:
    """The robot folder: a folder path, a robot.toml path, or a robot name on the search path."""
    p = Path(name_or_path)
    if locations.is_dir(p):
        return p.resolve()
    if p.name == "robot.toml" and locations.is_file(p):
        return p.parent.resolve()
    found = locations.find("robots", str(name_or_path))
    if found is not None:
        return found
    known = ", ".join(list_robots()) or "none"
    raise RobotFileError(f"robot {str(name_or_path)!r} not found: not a folder, and not one of the robots in "
                         f"{locations.describe('robots')} ({known})")


# --- field validation ------------------------------------------------------------------------
ROBOT_KEYS = ("name", "description", "urdf", "tool_frame", "default_path", "locked_joints", "massless_links")
DRIVE_KEYS = ("description", "gear_ratio", "rotor_inertia", "max_speed_rpm", "acceleration_curve",
              "continuous_curve", "viscous_friction", "coulomb_friction", "motor_viscous_friction",
              "motor_coulomb_friction", "acceleration_limit")
JOINT_KEYS = ("name", "motor") + DRIVE_KEYS
TOP_KEYS = ("robot", "motors", "joints")
MOTOR_FIELDS = ("rotor_inertia", "max_speed_rpm", "acceleration_curve", "continuous_curve")  # errors name the motor
DRIVE_TABLE = ("max_speed_rpm", "acceleration_curve", "continuous_curve")  # all three, or the URDF's limits


def _check_keys(table: dict, known, where: str):
    """Unknown keys are errors: a misspelt optional field must not silently fall back to its default."""
    for key in table:
        if key not in known:
            raise RobotFileError(f"{where}: unknown field '{key}' (known fields: {', '.join(known)})")


def _field(table: dict, key: str, where: str, kind=float, required=True, default=None):
    """table[key] checked to be a finite number (kind float) or of type `kind`."""
    if key not in table:
        if required:
            raise RobotFileError(f"{where}: missing field '{key}'")
        return default
    val = table[key]
    if kind is float:
        if isinstance(val, bool) or not isinstance(val, (int, float)) or not math.isfinite(val):
            raise RobotFileError(f"{where}: field '{key}' must be a finite number, got {val!r}")
        return float(val)
    if not isinstance(val, kind):
        raise RobotFileError(f"{where}: field '{key}' must be a {kind.__name__}, got {val!r}")
    return val


def _curve(points, where: str, key: str, max_speed_rpm: float):
    """A motor-side torque-speed curve: [rpm, N m] points from 0 rpm, speeds strictly increasing,
    torques positive, reaching max_speed_rpm."""
    loc = f"{where}: field '{key}'"
    if not isinstance(points, list) or len(points) < 2:
        raise RobotFileError(f"{loc} must be a list of at least two [rpm, N m] points")
    for i, pt in enumerate(points):
        if (not isinstance(pt, list) or len(pt) != 2
                or any(isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v) for v in pt)):
            raise RobotFileError(f"{loc}: point {i} must be [speed_rpm, torque_Nm], got {pt!r}")
    arr = np.asarray(points, dtype=float)
    if arr[0, 0] != 0.0:
        raise RobotFileError(f"{loc}: the first point must be at speed 0 rpm, got {arr[0, 0]:g}")
    bad = np.nonzero(np.diff(arr[:, 0]) <= 0)[0]
    if bad.size:
        i = int(bad[0]) + 1
        raise RobotFileError(f"{loc}: speeds must be strictly increasing (point {i}: {arr[i, 0]:g} rpm after {arr[i - 1, 0]:g} rpm)")
    badt = np.nonzero(arr[:, 1] <= 0)[0]
    if badt.size:
        i = int(badt[0])
        raise RobotFileError(f"{loc}: torques must be positive (point {i}: {arr[i, 1]:g} N m)")
    if arr[-1, 0] < max_speed_rpm * (1 - 1e-9):
        raise RobotFileError(f"{loc}: the curve ends at {arr[-1, 0]:g} rpm, below max_speed_rpm = {max_speed_rpm:g}")
    return points


# --- the URDF: a file of the robot folder, or a file inside an installed Python distribution ----
def _package_file(spec: dict, where: str) -> Path:
    """The file `spec['file']` (a path ending, e.g. 'robots/ur_description/urdf/ur5_robot.urdf')
    among the files of the installed distribution `spec['package']` (importlib.metadata)."""
    _check_keys(spec, ("package", "file"), f"{where}: field 'urdf'")
    package = _field(spec, "package", f"{where}: field 'urdf'", kind=str)
    name = _field(spec, "file", f"{where}: field 'urdf'", kind=str)
    want = PurePosixPath(name).parts
    if not want or PurePosixPath(name).is_absolute():
        raise RobotFileError(f"{where}: field 'urdf': 'file' must be a relative path inside package {package!r}, got {name!r}")
    try:
        dist = importlib.metadata.distribution(package)
    except (importlib.metadata.PackageNotFoundError, ValueError):
        raise RobotFileError(f"{where}: field 'urdf' names package {package!r}, which is not installed "
                             f"(pip install {package})") from None
    hits = [f for f in (dist.files or []) if tuple(f.parts[-len(want):]) == want]
    if not hits:
        raise RobotFileError(f"{where}: field 'urdf': package {package!r} has no file {name!r}")
    if len(hits) > 1:
        raise RobotFileError(f"{where}: field 'urdf': {name!r} matches {len(hits)} files of package {package!r} "
                             f"({', '.join(map(str, hits))}); give a longer path")
    return Path(dist.locate_file(hits[0]))


def _urdf_path(head: dict, folder: Path, where: str) -> Path:
    """Where the URDF is: `urdf = "file.urdf"` (relative to the robot folder) or
    `urdf = { package = "...", file = "..." }` (inside an installed distribution)."""
    if "urdf" not in head:
        raise RobotFileError(f"{where}: missing field 'urdf'")
    spec = head["urdf"]
    if isinstance(spec, dict):
        urdf = _package_file(spec, where)
    elif isinstance(spec, str):
        urdf = folder / spec
    else:
        raise RobotFileError(f"{where}: field 'urdf' must be a file name or a table {{ package = ..., file = ... }}, got {spec!r}")
    if not locations.is_file(urdf):
        kind = locations.file_kind(urdf)
        what = "does not exist" if kind == "missing" else f"is {'a folder' if kind == 'folder' else kind}, not a regular file"
        raise RobotFileError(f"{where}: field 'urdf' names {urdf}, which {what}")
    return urdf


def _build_model(urdf: Path, where: str, massless=()):
    """(pinocchio model, name -> UrdfJoint) of the URDF that field 'urdf' of `where` names, after
    the checks of urdf_check.py, continuous joints made unbounded revolute ones; urdfdom's own
    stderr lines are captured, never shown."""
    joints = check_urdf(urdf, set(massless), where)
    text, continuous = continuous_as_revolute(urdf)
    named = f"{urdf} (field 'urdf' of {where})"
    with captured_stderr() as err:
        try:
            model = pin.buildModelFromXML(text) if text is not None else pin.buildModelFromUrdf(str(urdf))
        except Exception as exc:  # pinocchio raises plain ValueError/RuntimeError on bad XML
            model, why = None, str(exc)
    if model is None:
        extra = " ".join(err[0].split()) if err and err[0].strip() else ""
        raise RobotFileError(f"{named}: pinocchio could not read the URDF ({' '.join(why.split())}"
                             f"{'; ' + extra[:300] if extra else ''})")
    _unbound(model, continuous)
    return model, joints


def _unbound(model: pin.Model, names):
    """Infinite position limits for the joints `names` (the URDF's continuous joints)."""
    lo, hi = model.lowerPositionLimit.copy(), model.upperPositionLimit.copy()
    for name in names:
        i = model.joints[model.getJointId(name)].idx_q
        lo[i], hi[i] = -math.inf, math.inf
    model.lowerPositionLimit, model.upperPositionLimit = lo, hi


def _check_chain(model: pin.Model, urdf: Path, where: str, joints: dict):
    """Every joint left must have one degree of freedom (a floating or planar joint has more);
    the error names each other joint, its URDF type and its degrees of freedom."""
    bad = [i for i in range(1, model.njoints) if model.joints[i].nq != 1 or model.joints[i].nv != 1]
    if not bad:
        return
    kind = {i: joints[model.names[i]].type if model.names[i] in joints else model.joints[i].shortname() for i in bad}
    what = ", ".join(f"'{model.names[i]}' ({kind[i]}: {model.joints[i].nv} degrees of freedom)" for i in bad)
    many = len(bad) > 1
    raise RobotFileError(f"{urdf} (field 'urdf' of {where}): joint{'s' if many else ''} {what} "
                         f"{'are' if many else 'is'} not supported: a driven joint has one degree of freedom "
                         f"(revolute, continuous or prismatic); make {'them' if many else 'it'} fixed in the URDF")


def _massless(head: dict, where: str):
    """Field 'massless_links' of [robot]: URDF links meant to have no mass (urdf_check.py)."""
    names = head.get("massless_links", [])
    if not isinstance(names, list) or not all(isinstance(n, str) for n in names):
        raise RobotFileError(f"{where}: field 'massless_links' must be a list of link names, got {names!r}")
    return names


def _lock_joints(model: pin.Model, head: dict, where: str, urdf: Path) -> pin.Model:
    """Field 'locked_joints' of [robot]: joints of the URDF that are not part of the path (gripper
    fingers, a tool changer): a list of names (held at 0) or a table name = position (rad or m).
    They are removed from the model (pinocchio.buildReducedModel), their links kept rigidly at
    that position, so [[joints]] lists only the others."""
    spec = head.get("locked_joints")
    if spec is None:
        return model
    if isinstance(spec, list):
        spec = {name: 0.0 for name in spec}
    if not isinstance(spec, dict) or not spec:
        raise RobotFileError(f"{where}: field 'locked_joints' must be a list of joint names or a table "
                             f"name = position, got {spec!r}")
    names = [model.names[i] for i in range(1, model.njoints)]
    q_ref = pin.neutral(model)
    ids = []
    for name, value in spec.items():
        if not isinstance(name, str) or name not in names:
            raise RobotFileError(f"{where}: field 'locked_joints' names {name!r}, not a moving joint of "
                                 f"{urdf.name} ({', '.join(names)})")
        if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
            raise RobotFileError(f"{where}: field 'locked_joints': the position of {name!r} must be a finite number, got {value!r}")
        jid = model.getJointId(name)
        jnt = model.joints[jid]
        if jnt.nq != 1:    # a continuous joint is a revolute one here (_build_model)
            raise RobotFileError(f"{where}: field 'locked_joints': {name!r} is not a joint with one degree of freedom")
        q_ref[jnt.idx_q] = float(value)
        ids.append(jid)
    if len(ids) == len(names):
        raise RobotFileError(f"{where}: field 'locked_joints' locks every moving joint of {urdf.name}")
    return pin.buildReducedModel(model, ids, q_ref)


# --- one drive ------------------------------------------------------------------------------
class _Spec:
    """The fields of one joint: its [[joints]] table over its [motors.NAME] table. Errors name the
    table a field came from."""

    def __init__(self, joint: dict, jw: str, motor: dict | None = None, mw: str | None = None):
        self.joint, self.jw = joint, jw
        self.motor, self.mw = (motor or {}), (mw or jw)
        self.merged = {**self.motor, **joint}

    def where(self, key: str) -> str:
        """The table that holds `key`; for a missing key, the table it belongs in."""
        if key in self.joint:
            return self.jw
        return self.mw if key in self.motor or key in MOTOR_FIELDS else self.jw

    def number(self, key: str, default=None, minimum=None, strict=False):
        """A finite number; `minimum` (with `strict`: excluded) bounds it from below."""
        val = _field(self.merged, key, self.where(key), required=default is None, default=default)
        if minimum is not None and (val < minimum or (strict and val == minimum)):
            raise RobotFileError(f"{self.where(key)}: field '{key}' must be {'>' if strict else '>='} {minimum:g}, got {val:g}")
        return val

    def friction(self, kind: str, gear: float) -> float:
        """Joint-side friction from `<kind>_friction` (joint side) or `motor_<kind>_friction`
        (motor side: viscous x gear^2, Coulomb x |gear|, the gear reflecting torque and speed)."""
        joint_key, motor_key = f"{kind}_friction", f"motor_{kind}_friction"
        if joint_key in self.merged and motor_key in self.merged:
            raise RobotFileError(f"{self.where(motor_key)}: give '{joint_key}' (joint side) or '{motor_key}' "
                                 "(motor side), not both")
        if motor_key not in self.merged:
            return self.number(joint_key, default=0.0, minimum=0.0)
        scale = gear * gear if kind == "viscous" else abs(gear)
        return self.number(motor_key, minimum=0.0) * scale


def _drive(idx: int, jt, motors: dict, urdf_joint: str, where: str, urdf_limits: UrdfJoint, urdf: Path) -> Drive:
    """The Drive of [[joints]] entry #idx + 1, which must describe URDF joint `urdf_joint` (whose
    <limit> is `urdf_limits`, used when the entry gives no drive table)."""
    jw = f"{where} [[joints]] #{idx + 1}"
    if not isinstance(jt, dict):
        raise RobotFileError(f"{jw}: must be a table")
    name = _field(jt, "name", jw, kind=str)
    jw = f"{where} joint '{name}'"
    if name != urdf_joint:
        raise RobotFileError(f"{jw}: field 'name' must match URDF joint #{idx + 1} '{urdf_joint}' (same order as the URDF)")
    _check_keys(jt, JOINT_KEYS, jw)
    _field(jt, "description", jw, kind=str, required=False)
    if "motor" in jt:
        mname = _field(jt, "motor", jw, kind=str)
        if mname not in motors:
            raise RobotFileError(f"{jw}: field 'motor' names '{mname}', which is not in [motors] ({', '.join(motors) or 'none'})")
        spec = _Spec(jt, jw, motors[mname], f"{where} [motors.{mname}] (used by joint '{name}')")
    else:
        mname, spec = name, _Spec(jt, jw)
    table = _has_drive_table(spec)
    # with a drive table the gear is required (1 for a direct drive): its curves are motor side;
    # without one the limits are joint side and the gear only reflects rotor inertia and friction
    gear = spec.number("gear_ratio", default=None if table else 1.0)
    if gear == 0:
        raise RobotFileError(f"{spec.where('gear_ratio')}: field 'gear_ratio' must not be zero")
    jm = spec.number("rotor_inertia", default=0.0, minimum=0.0)
    nmax = spec.number("max_speed_rpm", minimum=0.0, strict=True) if table else None
    fv, fc = spec.friction("viscous", gear), spec.friction("coulomb", gear)
    amax = spec.number("acceleration_limit", default=math.inf, minimum=0.0, strict=True)
    if table:
        acc, cont = (TorqueSpeedCurve.from_motor(_curve(spec.merged[key], spec.where(key), key, nmax), abs(gear))
                     for key in ("acceleration_curve", "continuous_curve"))
        drive = Drive(name, mname, gear, jm, nmax, fv, fc, acc, cont, amax)
    else:
        effort, velocity = (_urdf_limit(urdf_limits, key, name, urdf, where) for key in ("effort", "velocity"))
        flat = TorqueSpeedCurve.flat(effort, velocity)   # joint side: the same torque at every speed
        rpm = velocity * abs(gear) * 60.0 / (2.0 * math.pi)   # the motor speed of the URDF's joint velocity
        drive = Drive(name, mname, gear, jm, rpm, fv, fc, flat, flat, amax, limit_source="URDF")
    _check_joint_side(drive, spec.where("gear_ratio"))
    return drive


def _has_drive_table(spec: _Spec) -> bool:
    """Whether the joint (or its motor) gives a drive table: all of DRIVE_TABLE, or none of it
    (then the URDF's limits); a part of it is an error naming the first missing field."""
    given = [key for key in DRIVE_TABLE if key in spec.merged]
    if given and len(given) < len(DRIVE_TABLE):
        key = next(k for k in DRIVE_TABLE if k not in spec.merged)
        raise RobotFileError(f"{spec.where(key)}: missing field '{key}' (a drive table gives "
                             f"{', '.join(DRIVE_TABLE)}; without all three the URDF's effort and velocity are the limits)")
    return bool(given)


def _urdf_limit(limits: UrdfJoint, key: str, joint: str, urdf: Path, where: str) -> float:
    """The URDF's <limit effort> or <limit velocity> of a joint without a drive table: a torque
    (force) or speed limit, so a positive number."""
    text = getattr(limits, key)
    use = "torque" if key == "effort" else "speed"
    fix = f"give it one in the URDF, or a drive table ({', '.join(DRIVE_TABLE)}) to joint '{joint}' in {where}"
    if text is None:
        raise RobotFileError(f"{urdf}: joint '{joint}' has no <limit {key}>, which is its {use} limit as robot.toml "
                             f"gives it no drive table; {fix}")
    try:
        value = float(text)
    except ValueError:
        value = math.nan
    if not (math.isfinite(value) and value > 0):
        raise RobotFileError(f"{urdf}: joint '{joint}': <limit {key}> = {text!r}, which is its {use} limit as robot.toml "
                             f"gives it no drive table, must be a finite number > 0; {fix}")
    return value


def _check_joint_side(d: Drive, where: str):
    """The joint-side figures (scaled by the gear) must be finite and the speed limit positive."""
    values = [d.speed_limit, d.armature, d.viscous_friction, d.coulomb_friction,
              *d.acceleration_curve.speed, *d.acceleration_curve.torque,
              *d.continuous_curve.speed, *d.continuous_curve.torque]
    if not all(math.isfinite(v) for v in values) or d.speed_limit <= 0:
        raise RobotFileError(f"{where}: field 'gear_ratio' = {d.gear_ratio:g} gives joint-side limits that are not "
                             "finite positive numbers")


# --- the robot --------------------------------------------------------------------------------
def _motor_tables(doc: dict, where: str) -> dict:
    """The [motors.NAME] tables, each a table of known fields."""
    motors = doc.get("motors", {})
    if not isinstance(motors, dict):
        raise RobotFileError(f"{where}: [motors] must be a table of motor tables")
    for mname, table in motors.items():
        if not isinstance(table, dict):
            raise RobotFileError(f"{where} [motors.{mname}]: must be a table")
        _check_keys(table, DRIVE_KEYS, f"{where} [motors.{mname}]")
        _field(table, "description", f"{where} [motors.{mname}]", kind=str, required=False)
    return motors


def _optional_str(head: dict, key: str, where: str):
    """An optional text field (None when absent)."""
    return _field(head, key, where, kind=str, required=False)


def _default_path(name: str | None, folder: Path, where: str) -> Path | None:
    """Field 'default_path': a file of the robot folder, else a path name on the search path
    (the shipped robots name theirs in data/paths/, the one home of paths)."""
    if name is None:
        return None
    if locations.is_file(folder / name):
        return folder / name
    found = locations.find("paths", name)
    if found is None:
        raise RobotFileError(f"{where}: field 'default_path' names {name!r}: not a file of {folder}, and not one of "
                             f"the paths in {locations.describe('paths')}")
    return found


def _joint_tables(doc: dict, motors: dict, urdf_joints, urdf: Path, where: str) -> list:
    """The [[joints]] entries, one per moving URDF joint; without [[joints]] and [motors], one
    entry per joint holding only its name (every limit from the URDF, no friction, no gear)."""
    joints = doc.get("joints")
    if joints is None and not motors:
        return [{"name": name} for name in urdf_joints]
    if not isinstance(joints, list) or not joints:
        raise RobotFileError(f"{where}: missing [[joints]] entries (one per actuated joint; leave out [motors] too "
                             "to take every joint's limits from the URDF)")
    if len(joints) != len(urdf_joints):
        raise RobotFileError(
            f"{where}: {len(joints)} [[joints]] entries but the URDF {urdf.name} has {len(urdf_joints)} moving joints ({', '.join(urdf_joints)})")
    return joints


def load_robot(name_or_path, check_default_path: bool = True) -> Robot:
    """Load and validate a robot folder (by name on the search path, or a folder path). Every problem is
    a RobotFileError naming the file and the field at fault; with check_default_path False, a
    default_path that is not found is not one: the robot then has none, and its
    default_path_problem says why (check-robot shows a robot whatever its path)."""
    folder = _resolve(name_or_path)
    toml_path = folder / "robot.toml"
    return robot_from_doc(load_toml(toml_path, RobotFileError), folder, str(toml_path), check_default_path)


def robot_from_urdf(urdf, tool_frame: str, name: str | None = None, joints=None, motors=None,
                    check_default_path: bool = True, **robot_fields) -> Robot:
    """A Robot built in Python, without a robot folder: the URDF file, the tool frame and the drive
    data as a robot.toml holds them (docs/adding-a-robot.md): `joints` the [[joints]] tables (a
    list of dicts: name, motor or gear_ratio, max_speed_rpm, acceleration_curve, ...), `motors` the
    [motors] tables ({name: dict}); without either, every joint takes the URDF's effort and
    velocity limits as flat torque and speed limits. robot_fields: the other [robot] fields
    (locked_joints, massless_links, default_path, description). Checked as a file is: every
    problem is a RobotFileError naming the field."""
    urdf = Path(urdf).expanduser().resolve()
    head = {"urdf": str(urdf), "tool_frame": tool_frame, "name": name or urdf.stem, **robot_fields}
    doc = {"robot": head}
    if joints is not None:
        doc["joints"] = list(joints)
    if motors is not None:
        doc["motors"] = dict(motors)
    return robot_from_doc(doc, urdf.parent, f"robot {head['name']} (built in Python)", check_default_path)


def robot_from_doc(doc: dict, folder: Path, where: str, check_default_path: bool = True) -> Robot:
    """The Robot of a robot.toml's tables (`doc`), its files relative to `folder`; `where` names the
    source in every error (load_robot: the file; robot_from_urdf: the robot)."""
    _check_keys(doc, TOP_KEYS, where)
    head = doc.get("robot")
    if not isinstance(head, dict):
        raise RobotFileError(f"{where}: missing table [robot]")
    hw = f"{where} [robot]"
    _check_keys(head, ROBOT_KEYS, hw)
    tool_frame = _field(head, "tool_frame", hw, kind=str)
    urdf = _urdf_path(head, folder, hw)
    massless = _massless(head, hw)
    model, urdf_limits = _build_model(urdf, hw, massless)
    model = _lock_joints(model, head, hw, urdf)
    _check_chain(model, urdf, hw, urdf_limits)
    motors = _motor_tables(doc, where)
    urdf_joints = [model.names[i] for i in range(1, model.njoints)]
    joints = _joint_tables(doc, motors, urdf_joints, urdf, where)
    drives = [_drive(i, jt, motors, urdf_joints[i], where, urdf_limits[urdf_joints[i]], urdf)
              for i, jt in enumerate(joints)]
    model.armature = np.array([d.armature for d in drives])
    if not model.existFrame(tool_frame):
        links = [f.name for f in model.frames if f.type == pin.FrameType.BODY]   # the URDF's links, in order
        raise RobotFileError(f"{hw}: field 'tool_frame' names '{tool_frame}', not a frame of {urdf.name} "
                             f"(its links: {', '.join(links)})")
    default_path, problem = None, ""
    try:
        default_path = _default_path(_optional_str(head, "default_path", hw), folder, hw)
    except RobotFileError as exc:
        if check_default_path:
            raise
        problem = str(exc)
    return Robot(name=_optional_str(head, "name", hw) or folder.name, folder=folder, model=model, tool_frame=tool_frame,
                 drives=drives, default_path=default_path, default_path_problem=problem,
                 description=_optional_str(head, "description", hw) or "")
