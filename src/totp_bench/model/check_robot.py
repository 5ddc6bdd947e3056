"""`totp-bench check-robot`: the figures of a robot that a robot builder can hold against hand
calculations, all joint side: gear ratio, reflected rotor inertia, speed limit, peak and
continuous torque at rest and at the speed limit, friction, gravity torque at the zero pose and
along the path, and the tool position at q = 0; per joint, its position limits and where its
torque and speed limits come from (the drive table of robot.toml, or the URDF's effort and
velocity).

A robot without a default path, or whose default path does not load, is shown all the same: the
path check is skipped and the report says why (a path asked for with --path must load).

The gravity check is static: the largest |gravity torque| of each joint along the path (sampled
by IK) against the torque limits at rest. Gravity alone above the continuous limit means the arm
cannot hold the path in continuous operation; above the peak, it cannot follow it at all."""

from dataclasses import dataclass, field

import numpy as np
import pinocchio as pin
from tabulate import tabulate

from ..errors import PathError
from .path_file import load_path

GRAVITY_SAMPLES = 201  # s samples along the path for the largest gravity torque
ROUND_OFF = 1e-9       # N m: gravity torques below it are printed as 0 (round-off of pinocchio)


@dataclass
class JointFigures:
    """One joint, joint side, SI units (N m, rad/s, kg m^2)."""
    name: str
    motor: str
    gear_ratio: float
    armature: float
    speed_limit: float
    peak_at_rest: float
    peak_at_max_speed: float
    continuous_at_rest: float
    continuous_at_max_speed: float
    viscous: float
    coulomb: float
    gravity_zero: float
    gravity_start: float = float("nan")     # at s = 0 of the path
    gravity_max: float = float("nan")       # largest |gravity| along the path
    gravity_max_s: float = float("nan")     # where
    limit_source: str = "drive table"       # of the torque and speed limits: "drive table" or "URDF"
    lower: float = float("-inf")            # position limits [rad, or m for a prismatic joint]
    upper: float = float("inf")
    prismatic: bool = False


@dataclass
class RobotCheck:
    robot: str
    folder: str
    tool_zero: np.ndarray                   # tool position at q = 0 [m]
    joints: list
    path_name: str | None = None
    path_note: str = ""                     # why there is no path check, when there is none
    warnings: list = field(default_factory=list)


def _joint_figures(robot, gravity_zero):
    out = []
    model = robot.model
    for j, (d, g0) in enumerate(zip(robot.drives, gravity_zero)):
        w = d.speed_limit
        out.append(JointFigures(
            name=d.joint, motor=d.motor, gear_ratio=d.gear_ratio, armature=d.armature, speed_limit=w,
            peak_at_rest=float(d.acceleration_curve(0.0)), peak_at_max_speed=float(d.acceleration_curve(w)),
            continuous_at_rest=float(d.continuous_curve(0.0)), continuous_at_max_speed=float(d.continuous_curve(w)),
            viscous=d.viscous_friction, coulomb=d.coulomb_friction, gravity_zero=float(g0),
            limit_source=d.limit_source, lower=float(model.lowerPositionLimit[j]),
            upper=float(model.upperPositionLimit[j]), prismatic=_is_prismatic(model, j + 1)))
    return out


def _is_prismatic(model, joint_id: int) -> bool:
    """pinocchio's prismatic joints: JointModelPX/PY/PZ and JointModelPrismaticUnaligned (the
    planar joint, also "JointModelP...", is refused by the loader)."""
    return model.joints[joint_id].shortname().startswith("JointModelP")


def _tool_at_zero(robot) -> np.ndarray:
    data = robot.model.createData()
    pin.framesForwardKinematics(robot.model, data, np.zeros(robot.nq))
    return data.oMf[robot.tool_frame_id].translation.copy()


def _add_path_gravity(robot, path, joints):
    """Gravity at the path start and its largest magnitude along the path, per joint."""
    s = np.linspace(0.0, 1.0, GRAVITY_SAMPLES)
    q = path.evaluate(s)[0]
    g = np.abs(np.array([robot.gravity(qk) for qk in q]))
    start = robot.gravity(q[0])
    for j, jf in enumerate(joints):
        k = int(np.argmax(g[:, j]))
        jf.gravity_start, jf.gravity_max, jf.gravity_max_s = float(start[j]), float(g[k, j]), float(s[k])


def _warnings(joints, path_name):
    out = []
    for jf in joints:
        for limit, what in ((jf.peak_at_rest, "peak"), (jf.continuous_at_rest, "continuous")):
            if jf.gravity_max > limit:
                out.append(f"joint {jf.name}: gravity alone ({jf.gravity_max:.4g} N m at s = {jf.gravity_max_s:.3f} of "
                           f"{path_name}) exceeds the {what} torque limit at rest ({limit:.4g} N m)")
                break  # above the peak implies above the continuous limit: say the worse once
    return out


def check_robot(robot, path_file=None) -> RobotCheck:
    """The figures of `robot` (a loaded Robot); gravity along `path_file`, or along the robot's
    default path when it has one."""
    gravity_zero = robot.gravity(np.zeros(robot.nq))
    joints = _joint_figures(robot, gravity_zero)
    report = RobotCheck(robot=robot.name, folder=str(robot.folder), tool_zero=_tool_at_zero(robot), joints=joints)
    path = load_path(path_file, robot) if path_file is not None else _default_path(robot, report)
    if path is not None:
        report.path_name = path.name
        _add_path_gravity(robot, path, joints)
        report.warnings = _warnings(joints, path.name)
    return report


def _default_path(robot, report):
    """The robot's default path, or None with report.path_note saying why there is none."""
    if robot.default_path is None:
        report.path_note = (f"the default path is not found ({robot.default_path_problem})" if robot.default_path_problem
                            else "the robot has no default path (field 'default_path' of [robot]); give --path")
        return None
    try:
        return load_path(robot.default_path, robot)
    except PathError as exc:
        report.path_note = f"the default path is invalid ({exc})"
        return None


def _limits_table(joints):
    """Per joint: the position limits (the URDF's; a continuous joint has none) and where the
    torque and speed limits come from."""
    rows = []
    for j in joints:
        unit, scale = ("m", 1.0) if j.prismatic else ("deg", 180.0 / np.pi)
        span = "unbounded (continuous)" if np.isinf(j.lower) and np.isinf(j.upper) else \
            f"{j.lower * scale:.6g} .. {j.upper * scale:.6g} {unit}"
        torque, speed = (("drive table (acceleration_curve, continuous_curve)", "drive table (max_speed_rpm)")
                         if j.limit_source == "drive table" else ("URDF <limit effort>, flat", "URDF <limit velocity>"))
        rows.append([j.name, span, torque, speed])
    return tabulate(rows, ["joint", "position limits (URDF)", "torque limits from", "speed limit from"])


def _drive_table(joints):
    rows = [[j.name, j.motor, j.gear_ratio, j.armature, j.speed_limit, np.degrees(j.speed_limit),
             j.peak_at_rest, j.peak_at_max_speed, j.continuous_at_rest, j.continuous_at_max_speed, j.viscous, j.coulomb]
            for j in joints]
    head = ["joint", "motor", "gear", "armature\nkg m^2", "qd_max\nrad/s", "qd_max\ndeg/s", "peak @0\nN m",
            "peak @max\nN m", "cont @0\nN m", "cont @max\nN m", "Fv\nN m s/rad", "Fc\nN m"]
    return tabulate(rows, head, floatfmt=("", "", ".6g", ".4g", ".4g", ".1f", ".4g", ".4g", ".4g", ".4g", ".4g", ".4g"))


def _torque(v: float) -> float:
    return 0.0 if abs(v) < ROUND_OFF else v


def _gravity_table(report):
    rows = []
    for j in report.joints:
        row = [j.name, _torque(j.gravity_zero)]
        if report.path_name is not None:
            g = _torque(j.gravity_max)
            row += [_torque(j.gravity_start), g, j.gravity_max_s if g else "", 100 * g / j.continuous_at_rest, 100 * g / j.peak_at_rest]
        rows.append(row)
    head = ["joint", "g(q=0)\nN m"]
    if report.path_name is not None:
        head += ["g(start)\nN m", "max|g| path\nN m", "at s", "of cont\n%", "of peak\n%"]
    return tabulate(rows, head, floatfmt=("", ".4g", ".4g", ".4g", ".3f", ".1f", ".1f"))


def render(report: RobotCheck) -> str:
    """The report as text: three tables (limits and their sources, drives, gravity), the tool
    position, why the path check is skipped (when it is), the warnings."""
    lines = [f"robot {report.robot} ({report.folder}): {len(report.joints)} joints; joint side, SI units",
             "", "limits (a joint without a drive table in robot.toml takes the URDF's effort and velocity):",
             _limits_table(report.joints), "",
             "drives (torque limits at rest and at the joint speed limit):", _drive_table(report.joints), "",
             "gravity torque (static, signed at a pose; magnitude along the path):" if report.path_name
             else "gravity torque (static) at the zero pose; no path: the path check is skipped", _gravity_table(report), ""]
    x, y, z = report.tool_zero
    lines.append(f"tool position at q = 0: ({x:.6f}, {y:.6f}, {z:.6f}) m")
    if report.path_note:
        lines.append(f"path check skipped: {report.path_note}")
    if report.path_name is not None:
        lines.append(f"path: {report.path_name}")
        lines += [f"WARNING: {w}" for w in report.warnings] or [
            "gravity alone stays below the continuous torque limit of every joint along the path"]
    return "\n".join(lines)
