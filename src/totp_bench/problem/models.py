"""The models a problem is planned on: the coefficients of tau = m sdd + c sd^2 + f sd + g per point
(paper eqs. 5-8) and the limits of one robot model, the headroom that lowers the limits for
planning, and the other models of a model set (robust planning: every stage's limits must hold
for every model; constraints.ConstraintRows stacks their rows).

Headroom (`--headroom torque=F,speed=F`): the plan is made on torque-speed curves scaled by
(1 - F_torque) and joint speed limits scaled by (1 - F_speed), so that the feedback of the
controller keeps that share of every drive; the checker, certified refinement and the execution
always use the robot's true limits (they read the robot, never the problem's scaled curves)."""

from dataclasses import dataclass
from typing import NamedTuple

import numpy as np
import pinocchio as pin

from ..errors import ProblemError
from ..model.curves import TorqueSpeedCurve
from ..model.robot import QD_DEADBAND


class Headroom(NamedTuple):
    """Fractions the planning limits are lowered by (module docstring); (0, 0) = the true limits."""
    torque: float = 0.0
    speed: float = 0.0

    def checked(self, what: str = "headroom") -> "Headroom":
        for name, v in self._asdict().items():
            if not (isinstance(v, (int, float)) and not isinstance(v, bool) and 0.0 <= v < 1.0):
                raise ProblemError(f"{what} {name}={v!r}: a fraction in [0, 1) (0.1 plans on limits 10 % lower)")
        return Headroom(float(self.torque), float(self.speed))

    @property
    def none(self) -> bool:
        return self.torque == 0.0 and self.speed == 0.0

    def describe(self) -> str:
        return "none" if self.none else f"torque={self.torque:g},speed={self.speed:g}"

    @classmethod
    def parse(cls, text: str, what: str = "--headroom") -> "Headroom":
        """'torque=0.1,speed=0.05' (either part may be left out; 'none' = no headroom)."""
        text = (text or "").strip()
        if text in ("", "none", "0"):
            return cls()
        parts = {}
        for item in text.split(","):
            key, sep, value = item.partition("=")
            key = key.strip()
            if not sep or key not in cls._fields or key in parts:
                raise ProblemError(f"{what} {text!r}: give torque=F,speed=F (fractions, e.g. torque=0.1,speed=0.05)")
            try:
                parts[key] = float(value)
            except ValueError:
                raise ProblemError(f"{what} {text!r}: {key}={value.strip()!r} is not a number") from None
        return cls(**parts).checked(what)


@dataclass(frozen=True)
class ModelCoefficients:
    """One model's coefficients at every point, (N, n) each, and its planning limits (headroom
    applied): what the rows of that model are built from."""
    name: str
    robot: object
    m: np.ndarray
    c: np.ndarray
    f: np.ndarray
    g: np.ndarray
    c_left: np.ndarray       # c with the q'' of the piece behind each point (far ends)
    g_left: np.ndarray       # g with the friction sign of the segment arriving (velocity reversals)
    curves: list             # joint-side torque-speed curves of the torque mode, scaled by the headroom
    vmax: np.ndarray         # joint speed limits, scaled by the headroom
    amax: np.ndarray         # joint acceleration limits (inf: none)


def friction_signs(qp, qpp):
    """sgn(q') with the dead band; where q'_j = 0 the sign of the motion ahead, sgn(q''_j) (a
    velocity reversal; 0 for a joint the path does not move)."""
    moving = np.abs(qp) > QD_DEADBAND
    ahead = np.where(np.abs(qpp) > QD_DEADBAND, np.sign(qpp), 0.0)
    return np.where(moving, np.sign(qp), ahead)


def coefficients(robot, q, qp, qpp, friction, sgn=None):
    """m, c, f, g at every point (paper eqs. 5-8) from pinocchio rnea; sgn = the Coulomb signs
    (default friction_signs(qp, qpp))."""
    model, data = robot.model, robot.model.createData()
    N, n = q.shape
    m = np.empty((N, n)); c = np.empty((N, n)); g = np.empty((N, n))
    zero = np.zeros(n)
    for k in range(N):
        gr = pin.rnea(model, data, q[k], zero, zero)
        m[k] = pin.rnea(model, data, q[k], zero, qp[k]) - gr
        c[k] = pin.rnea(model, data, q[k], qp[k], qpp[k]) - gr
        g[k] = gr
    f = np.zeros((N, n))
    if friction in ("coulomb", "full"):
        sgn = friction_signs(qp, qpp) if sgn is None else sgn
        g = g + robot.coulomb[None, :] * sgn
    if friction == "full":
        f = robot.viscous[None, :] * qp
    return m, c, f, g


def scaled_curves(curves, factor: float):
    """The curves with every torque multiplied by `factor` (the speeds kept)."""
    if factor == 1.0:
        return curves
    return [TorqueSpeedCurve(cv.speed, cv.torque * factor) for cv in curves]


def model_coefficients(robot, q, qp, qpp, qpp_left, friction, torque, headroom=Headroom(), name=None):
    """ModelCoefficients of `robot` at the points (q, q', q'' ahead and q'' behind each point)."""
    m, c, f, g = coefficients(robot, q, qp, qpp, friction)
    c_left = c.copy()
    junction = np.nonzero(np.any(qpp_left != qpp, axis=1))[0]
    if junction.size:  # c = M(q) q'' + C(q, q') q': only the q'' term differs
        c_left[junction] = coefficients(robot, q[junction], qp[junction], qpp_left[junction], "none")[1]
    g_left = g.copy()
    if friction in ("coulomb", "full"):   # arriving at a velocity reversal: the sign of the motion behind
        sgn_ahead, sgn_behind = friction_signs(qp, qpp), -friction_signs(np.zeros_like(qp), qpp_left)
        sgn_left = np.where(np.abs(qp) > QD_DEADBAND, sgn_ahead, sgn_behind)
        g_left = g + robot.coulomb[None, :] * (sgn_left - sgn_ahead)
    curves = scaled_curves(robot.curves(torque), 1.0 - headroom.torque)
    vmax = robot.speed_limits.astype(float)
    if headroom.speed:
        vmax = vmax * (1.0 - headroom.speed)
    return ModelCoefficients(name or robot.name, robot, m, c, f, g, c_left, g_left, curves, vmax,
                             robot.acceleration_limits.astype(float))


def limit_tables(curves):
    """The torque-speed curves as the kernels' tables: speeds W, torques T (n, P) and counts (n,)."""
    P = max(len(cv.speed) for cv in curves)
    n = len(curves)
    W = np.zeros((n, P)); T = np.zeros((n, P)); cnt = np.zeros(n, dtype=np.int64)
    for j, cv in enumerate(curves):
        p = len(cv.speed)
        W[j, :p], T[j, :p], cnt[j] = cv.speed, cv.torque, p
    return W, T, cnt


def same_joints(robot, other, where: str):
    """ProblemError unless `other` has the planning robot's joints (names and count): the rows of
    a model set share the path's q, q', q''."""
    if list(other.joint_names) != list(robot.joint_names):
        raise ProblemError(f"{where}: model {other.name!r} has joints {list(other.joint_names)}, the planning robot "
                           f"{robot.name!r} has {list(robot.joint_names)}: a model set must share the joints")
