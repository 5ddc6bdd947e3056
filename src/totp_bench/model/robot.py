"""A robot: pinocchio model (URDF + reflected rotor inertia as model.armature), drives (gears,
torque-speed curves, speed limits) and joint-side friction, its dynamics (inverse dynamics,
friction, torque limits) and the tool pose both ways (forward kinematics, and inverse kinematics
to place a path: `totp-bench pose`). Loaded from a robot folder by robot_file.py (the file
format)."""

import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import pinocchio as pin

from ..errors import RobotFileError, TotpError
from .curves import TorqueSpeedCurve

TORQUE_MODES = ("constant", "speed-dependent", "continuous")
FRICTION_MODES = ("none", "coulomb", "full")
QD_DEADBAND = 1e-9  # rad/s (and rad per unit s for q'): below it a joint counts as not moving
IK_TOL = 1e-10      # residual (m and rad) of a pose solve: that of the paths' IK (path.IK_TOL)
IK_MAX_ITER = 500   # damped Newton steps of a pose solve
IK_MAX_STEP = 0.5   # rad (m): largest joint change of one step, so a far seed cannot overshoot
IK_DAMPING = 1e-8   # (Levenberg-Marquardt) damping: finite steps near a singularity, exact at a solution


class PoseError(TotpError):
    """A joint vector of the wrong size, or a tool pose not reached (`totp-bench pose`)."""


@dataclass
class Drive:
    joint: str
    motor: str
    gear_ratio: float
    rotor_inertia: float          # motor side [kg m^2]
    max_speed_rpm: float
    viscous_friction: float       # joint side [N m s/rad]
    coulomb_friction: float       # joint side [N m]
    acceleration_curve: TorqueSpeedCurve
    continuous_curve: TorqueSpeedCurve
    acceleration_limit: float = math.inf  # joint side [rad/s^2], optional
    limit_source: str = "drive table"     # "drive table" (robot.toml's curves and max_speed_rpm) or
                                          # "URDF" (its effort and velocity: flat torque, speed limit)

    @property
    def speed_limit(self) -> float:
        """Joint speed limit [rad/s] = motor max speed / gear ratio (paper eq. 10)."""
        return self.max_speed_rpm * 2.0 * math.pi / 60.0 / abs(self.gear_ratio)

    @property
    def armature(self) -> float:
        """Reflected rotor inertia gear_ratio^2 * rotor_inertia [kg m^2] (pinocchio model.armature)."""
        return self.gear_ratio * self.gear_ratio * self.rotor_inertia  # a product: inf, not OverflowError


@dataclass
class Robot:
    name: str
    folder: Path
    model: pin.Model
    tool_frame: str
    drives: list
    default_path: Path | None = None
    description: str = ""
    default_path_problem: str = ""   # why default_path is None though robot.toml names one
                                     # (robot_file.load_robot(..., check_default_path=False))
    _data: pin.Data = field(default=None, repr=False)

    def __post_init__(self):
        self._data = self.model.createData()
        self.tool_frame_id = self.model.getFrameId(self.tool_frame)

    @property
    def data(self) -> pin.Data:
        return self._data

    @property
    def nq(self) -> int:
        return self.model.nq

    @property
    def joint_names(self):
        return [d.joint for d in self.drives]

    @property
    def speed_limits(self) -> np.ndarray:
        return np.array([d.speed_limit for d in self.drives])

    @property
    def acceleration_limits(self) -> np.ndarray:
        return np.array([d.acceleration_limit for d in self.drives])

    @property
    def viscous(self) -> np.ndarray:
        return np.array([d.viscous_friction for d in self.drives])

    @property
    def coulomb(self) -> np.ndarray:
        return np.array([d.coulomb_friction for d in self.drives])

    def curves(self, mode: str):
        """Joint-side torque limit curve of every joint for a torque mode:
        constant = flat peak torque at every speed (the paper's "conservative" case);
        speed-dependent = the acceleration/deceleration area (the paper's velocity-dependent case);
        continuous = the continuous operation area."""
        if mode == "constant":
            return [TorqueSpeedCurve.flat(d.acceleration_curve.peak, d.speed_limit) for d in self.drives]
        if mode == "speed-dependent":
            return [d.acceleration_curve for d in self.drives]
        if mode == "continuous":
            return [d.continuous_curve for d in self.drives]
        raise RobotFileError(f"unknown torque mode {mode!r}; use one of {', '.join(TORQUE_MODES)}")

    def torque_limits(self, qd, mode: str) -> np.ndarray:
        qd = np.asarray(qd, dtype=float)
        return np.array([c(qd[..., j]) for j, c in enumerate(self.curves(mode))]).T

    def friction_torque(self, qd, friction: str, direction=None) -> np.ndarray:
        """Joint friction Fv qd + Fc sgn(qd). |qd| <= QD_DEADBAND counts as standing still; then the
        sign is taken from `direction` (q' of the path: the direction of motion, paper eq. 8 with
        sd >= 0) when given, and a joint the path does not move (|q'| <= QD_DEADBAND) gets none."""
        qd = np.asarray(qd, dtype=float)
        if friction == "none":
            return np.zeros_like(qd)
        moving = np.abs(qd) > QD_DEADBAND
        sgn = np.where(moving, np.sign(qd), 0.0)
        if direction is not None:
            d = np.asarray(direction, dtype=float)
            sgn = np.where(moving, sgn, np.where(np.abs(d) > QD_DEADBAND, np.sign(d), 0.0))
        tau = self.coulomb * sgn
        if friction == "full":
            tau = tau + self.viscous * qd
        return tau

    def inverse_dynamics(self, q, qd, qdd, friction: str = "full", direction=None) -> np.ndarray:
        """Joint torque: pinocchio rnea (rigid bodies + armature) plus friction."""
        tau = pin.rnea(self.model, self._data, np.asarray(q, float), np.asarray(qd, float), np.asarray(qdd, float))
        return np.array(tau) + self.friction_torque(qd, friction, direction)

    def gravity(self, q) -> np.ndarray:
        return np.array(pin.computeGeneralizedGravity(self.model, self._data, np.asarray(q, float)))

    # --- the tool pose ------------------------------------------------------------------------
    def check_joint_vector(self, q, what: str = "the joint vector") -> np.ndarray:
        """q as a float array of one finite value per joint; else a PoseError naming `what`."""
        q = np.asarray(q, dtype=float).ravel()
        if q.size != self.nq:
            raise PoseError(f"{what} has {q.size} value{'s' if q.size != 1 else ''}, {self.name} has {self.nq} joints "
                            f"({', '.join(self.joint_names)})")
        if not np.all(np.isfinite(q)):
            raise PoseError(f"{what} must hold finite numbers, got {q.tolist()}")
        return q

    def tool_pose(self, q) -> pin.SE3:
        """The tool frame's pose in the base frame at the joint vector q (rad; m for a prismatic joint)."""
        data = self.model.createData()   # not self.data: a pose query leaves the dynamics' data alone
        pin.framesForwardKinematics(self.model, data, self.check_joint_vector(q))
        return data.oMf[self.tool_frame_id].copy()

    def inverse_kinematics(self, rotation, position, seed) -> np.ndarray:
        """A joint vector within the joint limits at which the tool frame has this pose (rotation
        3x3, position m), by damped Newton steps from `seed` (_newton). The error is pinocchio's
        log6 of the pose error in the tool frame, as in the paths' IK (path.CartesianPath._solve,
        which starts next to its answer, a neighbouring point of the path; this one may start far
        from it, hence the damping and the bounded step).

        Two tries, both deterministic. First the limits aside, then the revolute joints turned by
        whole turns into their limits (an angle of -137 deg is the joint's 223 deg). If a joint is
        still outside, again from the seed with every step clipped into the limits (a solution
        inside them that the free steps went past). Either way the solution is on the seed's
        branch: another branch needs another seed. A redundant arm gets minimum-norm steps
        (J^T (J J^T + damping)^-1), so the solution nearest the seed in that sense. An unbounded
        (continuous) joint's angle is returned in [-pi, pi)."""
        data = self.model.createData()
        target = pin.SE3(np.asarray(rotation, dtype=float), np.asarray(position, dtype=float))
        lo, hi = self.model.lowerPositionLimit, self.model.upperPositionLimit
        seed = self.check_joint_vector(seed, "the seed")
        q, ok = self._newton(data, target, seed, np.full(self.nq, -np.inf), np.full(self.nq, np.inf))
        q = self._into_limits(q) if ok else None
        if q is None:
            q, ok = self._newton(data, target, np.clip(seed, lo, hi), lo, hi)
            if not ok:
                raise self._unreached(data, target, q)
        return self._wrapped(q)

    def _newton(self, data, target, q, lo, hi):
        """(q, converged): damped Newton steps to the target pose, each clipped into [lo, hi]."""
        q = np.array(q, dtype=float)
        for _ in range(IK_MAX_ITER):
            err = self._pose_error(data, q, target).vector
            if np.linalg.norm(err) < IK_TOL:
                return q, True
            J = pin.computeFrameJacobian(self.model, data, q, self.tool_frame_id, pin.LOCAL)
            step = J.T @ np.linalg.solve(J @ J.T + IK_DAMPING * np.eye(6), err)
            step *= min(1.0, IK_MAX_STEP / max(np.abs(step).max(), 1e-300))
            q = np.clip(q + step, lo, hi)
        return q, False

    def _into_limits(self, q):
        """q with each revolute joint outside its limits turned by whole turns to the same angle
        at or above its lower limit; None if a joint is still outside (or is prismatic)."""
        lo, hi = self.model.lowerPositionLimit, self.model.upperPositionLimit
        q = q.copy()
        for j in np.nonzero(self._revolute() & ((q < lo) | (q > hi)))[0]:
            q[j] = lo[j] + (q[j] - lo[j]) % (2 * np.pi) if np.isfinite(lo[j]) else hi[j] - (hi[j] - q[j]) % (2 * np.pi)
        return q if np.all((q >= lo) & (q <= hi)) else None

    def _revolute(self) -> np.ndarray:
        """Which joints are revolute (pinocchio's JointModelR...: RX, RY, RZ, RevoluteUnaligned)."""
        return np.array([self.model.joints[i].shortname().startswith("JointModelR") for i in range(1, self.model.njoints)])

    def _unreached(self, data, target, q) -> PoseError:
        miss = self._pose_error(data, q, target)
        lo, hi = self.model.lowerPositionLimit, self.model.upperPositionLimit
        held = [f"{n} at its {'lower' if v <= a else 'upper'} limit" for n, v, a, b in zip(self.joint_names, q, lo, hi)
                if v <= a or v >= b]
        return PoseError(f"no joint vector within the joint limits reaches this pose from the seed "
                         f"(closest: {1000 * np.linalg.norm(miss.linear):.3g} mm and "
                         f"{np.degrees(np.linalg.norm(miss.angular)):.3g} deg off"
                         f"{', with ' + ', '.join(held) if held else ''}): it is out of reach or outside the joint "
                         "limits, or another seed (--seed) finds it")

    def _wrapped(self, q) -> np.ndarray:
        """q with the angle of every unbounded joint in [-pi, pi) (the same pose, readable figures)."""
        free = np.isinf(self.model.lowerPositionLimit) & np.isinf(self.model.upperPositionLimit)
        return np.where(free, (q + np.pi) % (2 * np.pi) - np.pi, q)

    def _pose_error(self, data, q, target) -> pin.Motion:
        """log6 of the tool pose at q against the target, in the tool frame (m, rad)."""
        pin.framesForwardKinematics(self.model, data, q)
        return pin.log6(data.oMf[self.tool_frame_id].actInv(target))
