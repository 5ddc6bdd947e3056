"""A robot: pinocchio model (URDF + reflected rotor inertia as model.armature), drives (gears,
torque-speed curves, speed limits) and joint-side friction, and its dynamics (inverse dynamics,
friction, torque limits). Loaded from a robot folder by robot_file.py (the file format)."""

import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import pinocchio as pin

from ..errors import RobotFileError
from .curves import TorqueSpeedCurve

TORQUE_MODES = ("constant", "speed-dependent", "continuous")
FRICTION_MODES = ("none", "coulomb", "full")
QD_DEADBAND = 1e-9  # rad/s (and rad per unit s for q'): below it a joint counts as not moving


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
