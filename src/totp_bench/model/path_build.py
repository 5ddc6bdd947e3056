"""Paths built in Python, without a path file: the four kinds a path file describes (model/
path_file.py, docs/adding-a-robot.md), from arrays, in SI units (m and rad; the files use degrees
for joint angles). Each returns the JointPath load_path would build from the equivalent file, so a
solver cannot tell them apart:

    tb.stadium(robot, centre=[0.45, 0, 0.3], straight_length=0.1, diameter=0.1, q_seed=q0)
    tb.circle(robot, centre=[0.4, 0, 0.3], radius=0.05, q_seed=q0)
    tb.cartesian_waypoints(robot, [[0.4, -0.1, 0.3], [0.4, 0.1, 0.3], [0.5, 0.1, 0.3]], blend_radius=0.02, q_seed=q0)
    tb.joint_waypoints(robot, np.radians([[0, 10, 20, 0, 30, 0], [20, 0, 10, 0, 40, 0]]))

The tool orientation is fixed along a Cartesian path: `rotation`, a 3x3 matrix in the base frame
(within 1e-4 of a rotation: replaced by the nearest one, with a RotationWarning), or `quaternion`
(x, y, z, w), or `rpy_deg` (roll, pitch, yaw in degrees, pinocchio's R = Rz(yaw) Ry(pitch)
Rx(roll)): at most one of them, as in a path file (geometry.rotation_from_table); default: the
tool's orientation at q_seed, so a path placed with `totp-bench pose` keeps the orientation the
seed has. q_seed is the IK seed at s = 0 (rad)."""

import numpy as np

from ..errors import PathError
from .geometry import Circle, Polyline, Stadium, quaternion_matrix, rpy_matrix
from .path import CartesianPath, SplinePath


def _seed(robot, q_seed) -> np.ndarray:
    q = np.asarray(q_seed, float) if q_seed is not None else None
    if q is None or q.shape != (robot.nq,) or not np.all(np.isfinite(q)):
        raise PathError(f"q_seed: give the IK seed at s = 0, {robot.nq} joint angles of {robot.name} (rad)")
    return q


def _rotation(robot, q_seed, rotation, quaternion=None, rpy_deg=None):
    """The fixed tool orientation: `rotation`, `quaternion` or `rpy_deg` as given (one at most),
    else the tool's at q_seed (forward kinematics)."""
    given = [k for k, v in (("rotation", rotation), ("quaternion", quaternion), ("rpy_deg", rpy_deg)) if v is not None]
    if len(given) > 1:
        raise PathError(f"give one tool orientation, not {' and '.join(given)}")
    if quaternion is not None:
        return quaternion_matrix(quaternion, "quaternion")
    if rpy_deg is not None:
        return rpy_matrix(rpy_deg, "rpy_deg")
    if rotation is not None:
        return rotation
    return robot.tool_pose(q_seed).rotation.copy()


def _cartesian(robot, geometry_cls, q_seed, orientation, name, fixed_joint, **kw) -> CartesianPath:
    from .path_file import _fixed_joint
    q0 = _seed(robot, q_seed)
    fixed_joint = _fixed_joint({"ik_fixed_joint": fixed_joint}, f"path {name}", robot)   # a redundant arm's joint
    try:
        geom = geometry_cls(rotation=_rotation(robot, q0, *orientation), **kw)
    except PathError as exc:
        raise PathError(f"path {name}: {exc}") from None
    return CartesianPath(robot, geom, q0, name=name, fixed_joint=fixed_joint)


def stadium(robot, centre, straight_length, diameter, q_seed, long_axis=(0, 1, 0), normal=(0, 0, 1), rotation=None,
            quaternion=None, rpy_deg=None, name="stadium", fixed_joint=None) -> CartesianPath:
    """The paper's rounded rectangle (section 6.1; geometry.Stadium): two semicircles of
    `diameter` [m] whose centres are `straight_length` [m] apart about `centre`, the straight
    sides along `long_axis`, in the plane of `normal`."""
    return _cartesian(robot, Stadium, q_seed, (rotation, quaternion, rpy_deg), name, fixed_joint, centre=centre,
                      long_axis=long_axis, normal=normal, straight_length=float(straight_length), diameter=float(diameter))


def circle(robot, centre, radius, q_seed, normal=(0, 0, 1), start_direction=(1, 0, 0), rotation=None,
           quaternion=None, rpy_deg=None, name="circle", fixed_joint=None) -> CartesianPath:
    """One full turn of `radius` [m] about `centre`, counter-clockwise about `normal`, from
    centre + radius * start_direction (geometry.Circle)."""
    return _cartesian(robot, Circle, q_seed, (rotation, quaternion, rpy_deg), name, fixed_joint, centre=centre,
                      radius=float(radius), normal=normal, start_direction=start_direction)


def cartesian_waypoints(robot, points, blend_radius, q_seed, rotation=None, quaternion=None, rpy_deg=None,
                        name="polyline", fixed_joint=None) -> CartesianPath:
    """Straight segments through `points` (k x 3, m, base frame), each corner blended by the
    tangent arc of `blend_radius` [m] (geometry.Polyline)."""
    return _cartesian(robot, Polyline, q_seed, (rotation, quaternion, rpy_deg), name, fixed_joint, points=points,
                      blend_radius=float(blend_radius))


def joint_waypoints(robot, waypoints, s=None, name="joint-waypoints") -> SplinePath:
    """A cubic spline through joint vectors (k x n, rad; not-a-knot, a line for two), at the path
    parameters `s` (default: proportional to the joint-space distance), held against the URDF's
    joint limits as a path file's is."""
    from .path_file import _check_joint_limits
    W = np.asarray(waypoints, float)
    if W.ndim != 2 or W.shape[1] != robot.nq or not np.all(np.isfinite(W)):
        raise PathError(f"path {name}: waypoints must be rows of {robot.nq} finite joint angles of {robot.name} (rad)")
    path = SplinePath(W, s=s, name=name)
    _check_joint_limits(path, robot, f"path {name}")
    return path
