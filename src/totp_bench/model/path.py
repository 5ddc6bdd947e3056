"""Joint-space paths q(s), s in [0, 1], with exact q'(s) and q''(s).

- CartesianPath: a tool path (geometry.py: a stadium or a blended polyline) tracked by inverse
  kinematics with pinocchio, staying on the branch of the seed by continuation. q' = J^-1 [p'; 0] and q'' = J^-1([p''; 0] - (dJ/ds) q'),
  with the drift (dJ/ds) q' taken from pinocchio's classical frame acceleration at (q, q', 0).
  Nothing here uses finite differences of IK samples.
- SplinePath: a C2 cubic spline through joint-space waypoints (for tests and users without a
  Cartesian path).

At a breakpoint (line/arc junction) q'' jumps; every function here returns the one-sided value of
the piece AHEAD (s+), the value the constraints of the segment starting there use, except
`qpp_left`, the value of the piece BEHIND (s-), used by the segment arriving there."""

import tomllib
from abc import ABC, abstractmethod
from pathlib import Path as FsPath

import numpy as np
import pinocchio as pin
from scipy.interpolate import CubicSpline

from ..errors import PathError
from .geometry import check_keys, polyline_from_table, stadium_from_table

IK_TOL = 1e-10        # residual (m and rad) of the IK solution
MAX_IK_STEP = 0.002   # largest s step of the continuation (keeps one branch)
ANCHORED_STEP = 0.01  # largest step from a point already solved nearby (anchors): the second-order
                      # prediction from its q', q'' is within 1e-5 rad there


class JointPath(ABC):
    name = "path"
    breakpoints = np.zeros(0)

    @abstractmethod
    def evaluate(self, s, anchors=None):
        """q, q', q'' at the given s (each shape (len(s), n)); `anchors` (points already
        evaluated) may speed it up, never change it beyond the IK tolerance."""

    def qpp_left(self, s, q, qp):
        """q'' of the piece behind s (s-), given q and q' there (continuous); equal to the value
        ahead except at a breakpoint. A path without breakpoints returns its q''."""
        return self.evaluate(s)[2]

    def pieces(self):
        """Edges of the smooth pieces, [0, b1, ..., 1]."""
        return np.concatenate([[0.0], np.asarray(self.breakpoints, float), [1.0]])


class SplinePath(JointPath):
    def __init__(self, waypoints, s=None, name="joint-spline"):
        W = np.asarray(waypoints, dtype=float)
        if W.ndim != 2 or W.shape[0] < 2:
            raise PathError("waypoints must be a list of at least two joint vectors")
        if s is None:
            d = np.linalg.norm(np.diff(W, axis=0), axis=1)
            s = np.concatenate([[0.0], np.cumsum(d)])
            if s[-1] == 0:
                raise PathError("waypoints are all identical")
            s = s / s[-1]
        s = np.asarray(s, dtype=float)
        if s[0] != 0 or s[-1] != 1 or np.any(np.diff(s) <= 0):
            raise PathError("waypoint s values must increase strictly from 0 to 1")
        self.name = name
        self.n = W.shape[1]
        self._sp = CubicSpline(s, W, bc_type="natural" if W.shape[0] == 2 else "not-a-knot")  # 2 points: a line
        self.breakpoints = np.zeros(0)

    def evaluate(self, s, anchors=None):
        s = np.atleast_1d(np.asarray(s, dtype=float))
        return self._sp(s), self._sp(s, 1), self._sp(s, 2)


class CartesianPath(JointPath):
    """A tool path tracked by IK. `source` (the path file) prefixes every error."""

    def __init__(self, robot, geometry, q_seed, name="cartesian", source=""):
        self.robot, self.geometry, self.name, self.source = robot, geometry, name, source
        self.n = robot.nq
        self.breakpoints = np.asarray(geometry.breakpoints, dtype=float)
        self.length = geometry.length
        self._data = robot.model.createData()
        q0 = np.asarray(q_seed, dtype=float)
        if q0.shape != (self.n,):
            raise self._error(f"IK seed has {q0.size} values, the robot has {self.n} joints")
        # first solve from the seed (may need many iterations); later ones continue from here
        self._q_start = self._solve(0.0, geometry.evaluate([0.0])[0][0], q0, max_iter=200)

    def _error(self, message: str) -> PathError:
        return PathError(f"{self.source}: {message}" if self.source else message)

    # --- IK by continuation ------------------------------------------------------------
    def _solve(self, s, p, q, max_iter=30):
        """Newton iterations (pinocchio log6 error, frame Jacobian) to the pose at s."""
        model, data, fid = self.robot.model, self._data, self.robot.tool_frame_id
        target = pin.SE3(self.geometry.rotation, p)
        square = self.n == 6
        for _ in range(max_iter):
            pin.framesForwardKinematics(model, data, q)
            err = pin.log6(data.oMf[fid].actInv(target)).vector  # in the tool frame
            if np.linalg.norm(err) < IK_TOL:
                break
            J = pin.computeFrameJacobian(model, data, q, fid, pin.LOCAL)
            try:
                q = q + (np.linalg.solve(J, err) if square else np.linalg.lstsq(J, err, rcond=None)[0])
            except np.linalg.LinAlgError:
                raise self._error(f"the Jacobian is singular at s = {s:.6f} (a kinematic singularity)") from None
        else:
            raise self._error(f"inverse kinematics does not converge at s = {s:.6f} (the path leaves the workspace or meets a singularity)")
        lo, hi = model.lowerPositionLimit, model.upperPositionLimit
        bad = np.nonzero((q < lo - 1e-9) | (q > hi + 1e-9))[0]
        if bad.size:
            j = int(bad[0])
            raise self._error(f"the path leaves the limit of joint {self.robot.joint_names[j]} at s = {s:.6f} "
                            f"(q = {q[j]:.4f} rad outside [{lo[j]:.4f}, {hi[j]:.4f}])")
        return q

    def _derivatives(self, dp, ddp, q):
        """q' and q'' from the Jacobian and the classical-acceleration drift; returns J too."""
        model, data, fid = self.robot.model, self._data, self.robot.tool_frame_id
        J = pin.computeFrameJacobian(model, data, q, fid, pin.LOCAL_WORLD_ALIGNED)
        twist = np.concatenate([dp, np.zeros(3)])  # fixed orientation: zero angular rate
        Jinv = np.linalg.inv(J) if self.n == 6 else np.linalg.pinv(J)   # one factorisation, two solves
        qp = Jinv @ twist
        pin.forwardKinematics(model, data, q, qp, np.zeros(self.n))
        drift = pin.getFrameClassicalAcceleration(model, data, fid, pin.LOCAL_WORLD_ALIGNED).vector
        qpp = Jinv @ (np.concatenate([ddp, np.zeros(3)]) - drift)
        return qp, qpp, J

    def evaluate(self, s, anchors=None):
        """q, q', q'' at s. The continuation visits the requested s in order, with extra steps
        where they are far apart. `anchors` = (s_a, q_a, qp_a, qpp_a), points already solved on
        this path (a discretisation's): the continuation restarts from the nearest anchor below
        each s (one short IK step instead of a walk from s = 0); an s that is an anchor is
        returned as given."""
        s = np.atleast_1d(np.asarray(s, dtype=float))
        if s.size and (s.min() < 0 or s.max() > 1):
            raise self._error("path positions must lie in [0, 1]")
        order = np.argsort(s, kind="stable")
        a_s = np.zeros(0) if anchors is None else np.asarray(anchors[0], float)
        a_i = np.searchsorted(a_s, s, side="right") - 1 if a_s.size else np.full(s.size, -1)
        # the plan: (target s, output index or -1, anchor index to restart from or -1)
        targets, keep, restart = [], [], []
        prev, last_anchor = 0.0, -1
        for idx in order:
            ai = int(a_i[idx])
            if ai >= 0 and ai != last_anchor and a_s[ai] >= prev:
                targets.append(a_s[ai]); keep.append(-1); restart.append(ai)
                prev, last_anchor = a_s[ai], ai
            if ai >= 0 and a_s[ai] == s[idx]:
                targets.append(s[idx]); keep.append(idx); restart.append(ai)
                continue
            gap = s[idx] - prev
            step = ANCHORED_STEP if last_anchor >= 0 else MAX_IK_STEP
            extra = int(np.ceil(gap / step)) - 1 if gap > step else 0
            targets.extend(prev + gap * np.arange(1, extra + 1) / (extra + 1))
            keep.extend([-1] * extra); restart.extend([-1] * extra)
            targets.append(s[idx]); keep.append(idx); restart.append(-1)
            prev = s[idx]
        targets = np.asarray(targets)
        solve_idx = np.nonzero(np.asarray(restart, int) < 0)[0] if targets.size else np.zeros(0, int)
        P, DP, DDP = self.geometry.evaluate(targets[solve_idx]) if solve_idx.size else (None, None, None)
        Q = np.empty((s.size, self.n)); QP = np.empty_like(Q); QPP = np.empty_like(Q)
        Js = np.empty((solve_idx.size, 6, self.n))
        q, qp, qpp, s_prev = self._q_start.copy(), None, None, 0.0
        m = 0
        for i, st in enumerate(targets):
            if restart[i] >= 0:
                r = restart[i]
                q, qp, qpp, s_prev = anchors[1][r], anchors[2][r], anchors[3][r], st
            else:
                q = self._solve(st, P[m], self._predict(q, qp, qpp, st - s_prev))
                try:
                    qp, qpp, Js[m] = self._derivatives(DP[m], DDP[m], q)
                except np.linalg.LinAlgError:
                    raise self._error(f"the path meets a kinematic singularity at s = {st:.6f}") from None
                s_prev = st
                m += 1
            if keep[i] >= 0:
                Q[keep[i]], QP[keep[i]], QPP[keep[i]] = q, qp, qpp
        if solve_idx.size:
            sv = np.linalg.svd(Js, compute_uv=False)
            bad = np.nonzero(sv[:, -1] < 1e-6 * sv[:, 0])[0]
            if bad.size:
                raise self._error(f"the path meets a kinematic singularity at s = {targets[solve_idx[bad[0]]]:.6f}")
        return Q, QP, QPP

    def qpp_left(self, s, q, qp):
        """q'' from the piece behind s (module docstring); only breakpoints differ from evaluate."""
        s = np.atleast_1d(np.asarray(s, dtype=float))
        q = np.atleast_2d(q)
        out = np.empty((s.size, self.n))
        P, DP, DDP = self.geometry.evaluate(s, side="left")
        for i in range(s.size):
            out[i] = self._derivatives(DP[i], DDP[i], q[i])[1]
        return out

    @staticmethod
    def _predict(q, qp, qpp, h):
        if qp is None:
            return q
        return q + qp * h + 0.5 * qpp * h * h

    def tool_position(self, q):
        pin.framesForwardKinematics(self.robot.model, self._data, q)
        return self._data.oMf[self.robot.tool_frame_id].translation.copy()


PATH_TYPES = ("stadium", "polyline", "joint-waypoints")
WAYPOINT_KEYS = ("type", "name", "description", "waypoints_deg")
LIMIT_SAMPLES = 2001  # s samples at which a joint-space spline is held against the joint limits


def _path_table(path_file: FsPath) -> dict:
    try:
        with open(path_file, "rb") as fh:
            doc = tomllib.load(fh)
    except FileNotFoundError:
        raise PathError(f"{path_file}: file not found") from None
    except (tomllib.TOMLDecodeError, UnicodeDecodeError) as exc:
        raise PathError(f"{path_file}: not valid TOML ({exc})") from None
    except OSError as exc:
        raise PathError(f"{path_file}: cannot be read ({exc.strerror or exc})") from None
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


def _cartesian(path_file: FsPath, table: dict, where: str, robot, name: str) -> CartesianPath:
    make = stadium_from_table if table["type"] == "stadium" else polyline_from_table
    geom = make(table, where)
    return CartesianPath(robot, geom, _seed(table, where, robot), name=name, source=str(path_file))


def _waypoints(table: dict, where: str, robot, name: str) -> SplinePath:
    check_keys(table, WAYPOINT_KEYS, where)
    if "waypoints_deg" not in table:
        raise PathError(f"{where}: missing field 'waypoints_deg'")
    W = _degrees(table["waypoints_deg"], where, "waypoints_deg", "a list of joint vectors")
    if W.ndim != 2 or W.shape[1] != robot.nq:
        raise PathError(f"{where}: field 'waypoints_deg' needs rows of {robot.nq} joint angles")
    try:
        path = SplinePath(W, name=name)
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


def load_path(path_file, robot):
    """Build a JointPath from a path file (TOML, table [path] with a 'type': stadium, polyline or
    joint-waypoints; see docs/adding-a-robot.md). Every problem is a PathError naming the file and
    the field, or the s where the path leaves the workspace or a joint limit."""
    path_file = FsPath(path_file)
    table = _path_table(path_file)
    where = f"{path_file} [path]"
    kind = table.get("type")
    name = table.get("name", path_file.stem)
    if not isinstance(name, str):
        raise PathError(f"{where}: field 'name' must be a string, got {name!r}")
    if kind in ("stadium", "polyline"):
        return _cartesian(path_file, table, where, robot, name)
    if kind == "joint-waypoints":
        return _waypoints(table, where, robot, name)
    raise PathError(f"{where}: field 'type' must be one of {', '.join(PATH_TYPES)}, got {kind!r}")
