"""Plants: the robot "as it really is", which may differ from the planning model. A PlantSpec
describes the difference (a payload scale, an added mass, a scale on link masses, friction and
rotor inertia, or another robot folder with the same kinematics); plant_robot builds a NEW Robot
from the planning robot and a spec, never touching the given one. The file format of a set of
plants (a model set) is in plant_file.py; docs/adding-a-robot.md ("Plants and model sets").

Inertias. pinocchio keeps one spatial inertia per joint (model.inertias[j], in the joint frame):
the link the joint moves plus every link attached to it by fixed joints (merged by the URDF
parser). A link's own inertia is therefore read from the URDF (<link><inertial>: mass, origin
xyz/rpy, ixx..izz) and moved into the joint frame with the link's BODY frame placement
(model.frames[fid].placement, Inertia.se3Action). Scaling a link by f adds (f - 1) times its
inertia to its joint's body: the dynamic parameters (m, m c, I about the joint origin) are linear,
so this is exact; the centre of mass of the link is kept."""

import math
import xml.etree.ElementTree as ET
from dataclasses import dataclass, field, replace
from pathlib import Path

import numpy as np
import pinocchio as pin

from ..errors import PlantFileError, RobotFileError, one_line
from ..tomlfile import load_toml
from .robot import Robot
from .urdf_check import INERTIA_KEYS, _number

FK_TOLERANCE = 1e-9  # m and rad: another robot folder's tool frame must agree with the planning robot's
FK_SAMPLES = 5       # joint vectors compared: q = 0 and 4 fixed pseudo-random ones


@dataclass
class AddedMass:
    """A rigid body fixed to a frame of the model: `mass` [kg], its centre of mass `com` [m] in
    the frame, and its inertia about the centre of mass in the frame's axes [kg m^2], six numbers
    in URDF order (ixx, ixy, ixz, iyy, iyz, izz); zero (a point mass) by default."""
    frame: str
    mass: float
    com: tuple = (0.0, 0.0, 0.0)
    inertia: tuple = (0.0, 0.0, 0.0, 0.0, 0.0, 0.0)

    def matrix(self) -> np.ndarray:
        xx, xy, xz, yy, yz, zz = (float(v) for v in self.inertia)
        return np.array([[xx, xy, xz], [xy, yy, yz], [xz, yz, zz]])


@dataclass
class PlantSpec:
    """How a plant differs from the planning robot. Every scale is a positive factor (1 = as
    planned); per-joint ones are one number for every joint or a sequence, one per joint.

    robot: None (the planning robot) or a robot folder / name (load_robot) with the same joints
      and kinematics; the scales then apply to that robot.
    payload_link: the URDF link that is the robot's payload (the model set declares it);
    payload_scale: scales that link's mass and rotational inertia, its centre of mass kept.
    added_mass: AddedMass bodies fixed to frames of the model.
    link_mass_scale: one factor for every link (every body of the model, the payload too), or a
      mapping link name -> factor (the links not named keep theirs).
    viscous_scale, coulomb_scale: joint friction Fv, Fc; friction_scale sets both.
    rotor_inertia_scale: the rotor inertia Jm, so the armature G^2 Jm.
    where: how errors name the spec (plant_file.py: "FILE: plants[i]")."""
    name: str
    robot: str | None = None
    description: str = ""
    payload_link: str | None = None
    payload_scale: float = 1.0
    added_mass: tuple = ()
    link_mass_scale: object = 1.0
    viscous_scale: object = 1.0
    coulomb_scale: object = 1.0
    rotor_inertia_scale: object = 1.0
    friction_scale: object = None
    where: str = field(default="", compare=False)

    def __post_init__(self):
        if isinstance(self.added_mass, AddedMass):
            self.added_mass = (self.added_mass,)
        self.added_mass = tuple(self.added_mass)
        if self.friction_scale is not None:
            if not (_is_one(self.viscous_scale) and _is_one(self.coulomb_scale)):
                raise PlantFileError(f"{self.loc('friction_scale')}: give friction_scale or viscous_scale/"
                                     "coulomb_scale, not both")
            self.viscous_scale = self.coulomb_scale = self.friction_scale
            self.friction_scale = None

    def loc(self, key: str) -> str:
        """The field `key` of this spec, as errors name it."""
        return f"{self.where}.{key}" if self.where else f"plant {one_line(repr(self.name))}: {key}"

    def summary(self) -> str:
        """The fields that differ from the planning robot, e.g. "payload_scale = 1.2"."""
        parts = []
        if self.robot is not None:
            parts.append(f"robot = {self.robot}")
        for key in ("payload_scale", "link_mass_scale", "viscous_scale", "coulomb_scale", "rotor_inertia_scale"):
            val = getattr(self, key)
            if not _is_one(val):
                parts.append(f"{key} = {show(val)}")
        for a in self.added_mass:
            parts.append(f"added_mass {a.mass:g} kg at {a.frame} {show(list(a.com))} m")
        return ", ".join(parts) or "as planned"


def _is_one(val) -> bool:
    if isinstance(val, dict):
        return all(v == 1 for v in val.values())
    if isinstance(val, (list, tuple, np.ndarray)):
        return all(v == 1 for v in val)
    return val == 1


def show(val) -> str:
    """A TOML value as it reads in the file, on one line (for error messages)."""
    if isinstance(val, bool):
        text = "true" if val else "false"
    elif isinstance(val, str):
        text = '"' + val.replace("\\", "\\\\").replace('"', '\\"') + '"'
    elif isinstance(val, float):
        text = repr(val) if math.isfinite(val) else ("nan" if math.isnan(val) else ("inf" if val > 0 else "-inf"))
    elif isinstance(val, (list, tuple, np.ndarray)):
        text = "[" + ", ".join(show(v) for v in val) + "]"
    elif isinstance(val, dict):
        text = "{ " + ", ".join(f"{k} = {show(v)}" for k, v in val.items()) + " }"
    else:
        text = str(val)
    text = one_line(text)
    return text if len(text) <= 120 else text[:117] + "..."



# --- checks of a spec against a robot (plant_file.py checks types and signs first) ----------------
def _positive(val, loc: str) -> float:
    if isinstance(val, bool) or not isinstance(val, (int, float)) or not math.isfinite(val) or val <= 0:
        raise PlantFileError(f"{loc} = {show(val)}: must be a positive number")
    return float(val)


def _per_joint(spec: PlantSpec, key: str, robot: Robot) -> np.ndarray:
    """A per-joint scale as one factor per joint."""
    val, loc, n = getattr(spec, key), spec.loc(key), robot.nq
    if isinstance(val, (list, tuple, np.ndarray)):
        if len(val) != n:
            raise PlantFileError(f"{loc} = {show(val)}: must be one number or a list of {n} numbers, one per joint "
                                 f"({', '.join(robot.joint_names)})")
        return np.array([_positive(v, f"{loc}[{j}]") for j, v in enumerate(val)])
    return np.full(n, _positive(val, loc))


# --- the URDF links -------------------------------------------------------------------------------
def robot_urdf(robot: Robot) -> Path:
    """The URDF of a robot loaded from a folder (the robot.toml field 'urdf')."""
    from .robot_file import _urdf_path  # the one place that resolves the field
    toml = Path(robot.folder) / "robot.toml"
    doc = load_toml(toml, RobotFileError)
    head = doc.get("robot")
    if not isinstance(head, dict):
        raise RobotFileError(f"{toml}: missing table [robot]")
    return _urdf_path(head, Path(robot.folder), f"{toml} [robot]")


def _vector(text, what: str) -> np.ndarray:
    parts = (text or "0 0 0").split()
    if len(parts) != 3:
        raise RobotFileError(f"{what} must be three numbers, got {text!r}")
    return np.array([_number(p, what) for p in parts])


def urdf_link_inertias(urdf: Path) -> dict:
    """Every link of the URDF: name -> its <inertial> as a pin.Inertia in the link frame (the
    <origin xyz rpy> applied), or None for a link with no mass and no inertia (a frame)."""
    try:
        root = ET.parse(urdf).getroot()
    except (ET.ParseError, OSError) as exc:
        raise PlantFileError(f"{urdf}: could not read the URDF ({exc})") from None
    out = {}
    for link in root.iter("link"):
        name, el = link.get("name"), link.find("inertial")
        mass_el = el.find("mass") if el is not None else None
        mass = _number(mass_el.get("value"), f"{urdf}: link '{name}': <mass value>") if mass_el is not None else 0.0
        if el is None or mass < 0:
            out[name] = None
            continue
        origin = el.find("origin")
        xyz = _vector(origin.get("xyz") if origin is not None else None, f"{urdf}: link '{name}': <inertial><origin xyz>")
        rpy = _vector(origin.get("rpy") if origin is not None else None, f"{urdf}: link '{name}': <inertial><origin rpy>")
        iel = el.find("inertia")
        v = {k: _number(iel.get(k, "0") if iel is not None else "0", f"{urdf}: link '{name}': <inertia {k}>")
             for k in INERTIA_KEYS}
        inertia = np.array([[v["ixx"], v["ixy"], v["ixz"]], [v["ixy"], v["iyy"], v["iyz"]], [v["ixz"], v["iyz"], v["izz"]]])
        rot = pin.rpy.rpyToMatrix(*rpy)
        if mass == 0 and not np.any(inertia):
            out[name] = None      # a frame, not a body
        else:                     # mass 0 with an inertia: a massless link's axis inertia (massless_links)
            out[name] = pin.Inertia(mass, xyz, rot @ inertia @ rot.T)
    return out


def _from_params(params: np.ndarray) -> pin.Inertia:
    """pin.Inertia.FromDynamicParameters ([m, m c, Ixx, Ixy, Iyy, Ixz, Iyz, Izz about the origin]),
    also for a body of mass 0 (which it would turn into NaN)."""
    if params[0] != 0:
        return pin.Inertia.FromDynamicParameters(params)
    xx, xy, yy, xz, yz, zz = params[4:]
    return pin.Inertia(0.0, np.zeros(3), np.array([[xx, xy, xz], [xy, yy, yz], [xz, yz, zz]]))


class _Links:
    """The links of a robot's URDF, each as (joint id, inertia in that joint's frame)."""

    def __init__(self, robot: Robot):
        self.robot = robot
        self._urdf = None
        self._inertias = None

    def load(self, loc: str):
        if self._inertias is None:
            try:
                self._urdf = robot_urdf(self.robot)
            except RobotFileError as exc:
                raise PlantFileError(f"{loc}: cannot read the links of robot {self.robot.name!r} ({exc})") from None
            self._inertias = urdf_link_inertias(self._urdf)

    def in_joint_frame(self, link: str, loc: str):
        """(joint id, the link's own inertia in that joint's frame)."""
        self.load(loc)
        model = self.robot.model
        if link not in self._inertias or not model.existFrame(link, pin.FrameType.BODY):
            named = sorted(k for k, v in self._inertias.items() if v is not None)
            raise PlantFileError(f"{loc}: {link!r} is not a link of {self._urdf} (links with an inertia: {', '.join(named)})")
        if self._inertias[link] is None:
            raise PlantFileError(f"{loc}: link {link!r} of {self._urdf} has no mass and no inertia: nothing to scale")
        frame = model.frames[model.getFrameId(link, pin.FrameType.BODY)]
        if frame.parentJoint == 0:
            raise PlantFileError(f"{loc}: link {link!r} is fixed to the base: its mass does not move")
        return frame.parentJoint, frame.placement.act(self._inertias[link])


# --- another robot folder -------------------------------------------------------------------------
def _fk_samples(model: pin.Model) -> list:
    rng = np.random.default_rng(0)
    lo = np.maximum(model.lowerPositionLimit, -math.pi)
    hi = np.minimum(model.upperPositionLimit, math.pi)
    qs = [np.clip(np.zeros(model.nq), lo, hi)]
    qs += [lo + (hi - lo) * rng.uniform(0.1, 0.9, model.nq) for _ in range(FK_SAMPLES - 1)]
    return qs


def _tool_pose(robot: Robot, q):
    data = robot.model.createData()   # never the robot's own Data
    pin.framesForwardKinematics(robot.model, data, np.asarray(q, float))
    return data.oMf[robot.tool_frame_id]


def check_same_kinematics(planning: Robot, other: Robot, loc: str):
    """PlantFileError unless `other` has the planning robot's joints (names, order) and its tool
    frame at the same pose (to FK_TOLERANCE, m and rad) at FK_SAMPLES joint vectors."""
    if other.joint_names != planning.joint_names:
        raise PlantFileError(f"{loc}: robot {other.name!r} has the joints {', '.join(other.joint_names)}, the planning "
                             f"robot {planning.name!r} {', '.join(planning.joint_names)}: a plant must have the same joints")
    for q in _fk_samples(planning.model):
        a, b = _tool_pose(planning, q), _tool_pose(other, q)
        dp = float(np.linalg.norm(a.translation - b.translation))
        dr = float(np.linalg.norm(pin.log3(a.rotation.T @ b.rotation)))
        if not (dp <= FK_TOLERANCE and dr <= FK_TOLERANCE):
            qt = ", ".join(f"{v:.4g}" for v in q)
            raise PlantFileError(f"{loc}: the kinematics differ: at q = [{qt}] rad the tool frame {other.tool_frame!r} "
                                 f"of robot {other.name!r} is {dp:.3g} m and {dr:.3g} rad away from the tool frame "
                                 f"{planning.tool_frame!r} of the planning robot {planning.name!r} (a plant may differ "
                                 "only in its dynamics)")


def _other_robot(planning: Robot, spec: PlantSpec) -> Robot:
    from .robot_file import load_robot
    loc = spec.loc("robot")
    if not isinstance(spec.robot, (str, Path)) or not str(spec.robot):
        raise PlantFileError(f"{loc} = {show(spec.robot)}: must be a robot folder or a robot name")
    try:
        other = load_robot(spec.robot)
    except RobotFileError as exc:
        raise PlantFileError(f"{loc} = {show(str(spec.robot))}: {exc}") from None
    check_same_kinematics(planning, other, f"{loc} = {show(str(spec.robot))}")
    return other


# --- building a plant -----------------------------------------------------------------------------
def _scaled(inertia: pin.Inertia, k: float) -> pin.Inertia:
    return pin.Inertia(inertia.mass * k, inertia.lever, inertia.inertia * k)


def _inertias(base: Robot, model: pin.Model, spec: PlantSpec):
    """Link scales (payload_scale included) and added masses, into model.inertias."""
    links = _Links(base)
    lms = spec.link_mass_scale
    if isinstance(lms, dict):
        k0 = 1.0
        factors = {}
        for link, f in lms.items():
            factors[link] = (_positive(f, f"{spec.loc('link_mass_scale')}.{link}"), f"{spec.loc('link_mass_scale')}.{link}")
    else:
        k0, factors = _positive(lms, spec.loc("link_mass_scale")), {}
    ps = _positive(spec.payload_scale, spec.loc("payload_scale"))
    if ps != 1:
        if not spec.payload_link:
            raise PlantFileError(f"{spec.loc('payload_scale')} = {ps:g}: no payload_link is declared (give "
                                 "payload_link = \"LINK\" at the top of the model-set file)")
        prev = factors.get(spec.payload_link, (k0, None))[0]
        factors[spec.payload_link] = (prev * ps, spec.loc("payload_scale"))
    deltas = {}
    for link, (f, loc) in factors.items():
        jid, own = links.in_joint_frame(link, loc)
        if f != k0:
            d = (f - k0) * own.toDynamicParameters()
            deltas[jid] = deltas.get(jid, 0.0) + d
    for jid in range(1, model.njoints):
        body = model.inertias[jid] if k0 == 1 else _scaled(model.inertias[jid], k0)
        if jid in deltas:
            body = _from_params(body.toDynamicParameters() + deltas[jid])
        model.inertias[jid] = body
    for i, a in enumerate(spec.added_mass):
        loc = spec.loc(f"added_mass[{i}]" if len(spec.added_mass) > 1 else "added_mass")
        if not isinstance(a, AddedMass):
            raise PlantFileError(f"{loc}: must be an AddedMass")
        if not model.existFrame(a.frame):
            raise PlantFileError(f"{loc}.frame = {show(a.frame)}: not a frame of robot {base.name!r}")
        frame = model.frames[model.getFrameId(a.frame)]
        if frame.parentJoint == 0:
            raise PlantFileError(f"{loc}.frame = {show(a.frame)}: fixed to the base, a mass there does not move")
        mass = _positive(a.mass, f"{loc}.mass")
        body = pin.Inertia(mass, np.asarray(a.com, float), a.matrix())
        model.inertias[frame.parentJoint] = model.inertias[frame.parentJoint] + frame.placement.act(body)


def plant_robot(robot: Robot, spec: PlantSpec) -> Robot:
    """A new Robot: `robot` (or the robot folder spec.robot, checked to have its kinematics)
    changed as `spec` says. The given robot, its model and drives are never modified."""
    base = robot if spec.robot is None else _other_robot(robot, spec)
    model = pin.Model(base.model)  # a copy
    _inertias(base, model, spec)
    fv = _per_joint(spec, "viscous_scale", base)
    fc = _per_joint(spec, "coulomb_scale", base)
    fr = _per_joint(spec, "rotor_inertia_scale", base)
    drives = [replace(d, viscous_friction=d.viscous_friction * fv[j], coulomb_friction=d.coulomb_friction * fc[j],
                      rotor_inertia=d.rotor_inertia * fr[j]) for j, d in enumerate(base.drives)]
    armature = np.array(base.model.armature, dtype=float)
    for j, d in enumerate(drives):
        if fr[j] != 1:
            armature[j] = d.armature
    model.armature = armature
    what = spec.description or spec.summary()
    desc = f"plant {spec.name!r} of {robot.name}: {what}"
    return Robot(name=f"{base.name} [{spec.name}]", folder=base.folder, model=model, tool_frame=base.tool_frame,
                 drives=drives, default_path=base.default_path, description=desc)


def plants(robot: Robot, model_set) -> list:
    """Every plant of a model set (a plant_file.ModelSet, a list of PlantSpec, or a file / name
    for plant_file.load_model_set), built from the planning robot."""
    if isinstance(model_set, (str, Path)):
        from .plant_file import load_model_set
        model_set = load_model_set(model_set, robot)
    specs = model_set.plants if hasattr(model_set, "plants") else list(model_set)
    return [plant_robot(robot, s) for s in specs]
