"""The plant: a Robot (model/robot.py) executed, with its forward dynamics, friction and drives.

- Forward dynamics: pinocchio's ABA, qdd = aba(q, qd, tau_applied - friction(qd)); model.armature
  (the reflected rotor inertia) is part of the model, so rnea(q, qd, aba(q, qd, tau)) = tau (to
  1e-15, pinocchio 4.1). No hand-written dynamics.
- Friction, the plant's own and always all of it (whatever friction mode the plan used):
  Fv qd + Fc tanh(qd / v_c), v_c = ExecutionSettings.coulomb_velocity (0.01 rad/s): exactly 0 at
  qd = 0, odd, 76 % of Fc at v_c and 99.5 % beyond 3 v_c; the smooth regularisation keeps an
  explicit integrator well posed (no sign switching) at the price of a stiff slope Fc / v_c at
  rest, which the RK4 step must resolve (stiffness()).
- Drives: the applied torque is the command clipped to the joint's speed-dependent (acceleration)
  torque-speed curve, robot.curves("speed-dependent")[j](|qd_j|), at the current joint speed, and
  0 beyond the joint's top speed (robot.speed_limits: no torque at all, the drive is off its
  curve). Optionally slewed first (the current loop): at most torque_rate x the joint's peak
  torque per second."""

import math

import numpy as np
import pinocchio as pin
from scipy.linalg import eigh

from . import _kernels as K
from .settings import ExecutionError

COULOMB_VELOCITY = 0.01   # [rad/s] default v_c (ExecutionSettings.coulomb_velocity)


class Plant:
    def __init__(self, robot, coulomb_velocity: float = COULOMB_VELOCITY):
        model = robot.model
        if model.nq != model.nv:
            raise ExecutionError(f"robot {robot.name}: nq = {model.nq} != nv = {model.nv}; the simulator takes "
                                 "1-DoF revolute or prismatic joints only")
        self.robot = robot
        self.model = model
        self.data = model.createData()          # its own Data: robot.data serves robot.inverse_dynamics
        self.n = model.nq
        self.viscous = np.array(robot.viscous, float)
        self.coulomb = np.array(robot.coulomb, float)
        self.coulomb_velocity = float(coulomb_velocity)
        self.inv_vc = 1.0 / self.coulomb_velocity
        self.tool_frame_id = robot.tool_frame_id
        curves = robot.curves("speed-dependent")
        self.curves = curves
        self.top_speed = np.array(robot.speed_limits, float)
        self.peak = np.array([c.peak for c in curves], float)
        m = max(len(c.speed) for c in curves)
        self._speed = np.full((self.n, m), np.inf)
        self._torque = np.zeros((self.n, m))
        self._npts = np.array([len(c.speed) for c in curves], np.int64)
        self._slope = np.zeros(self.n)
        for j, c in enumerate(curves):
            k = len(c.speed)
            self._speed[j, :k], self._torque[j, :k] = c.speed, c.torque
            if k >= 2:
                self._slope[j] = (c.torque[-1] - c.torque[-2]) / (c.speed[-1] - c.speed[-2])
        self._buf = np.zeros(self.n)

    # --- the pieces, one state at a time (tests, tools; the simulator calls the kernels) ------------
    def friction(self, qd) -> np.ndarray:
        """Fv qd + Fc tanh(qd / v_c) (module docstring)."""
        qd = np.asarray(qd, float)
        return self.viscous * qd + self.coulomb * np.tanh(qd * self.inv_vc)

    def torque_limit(self, qd) -> np.ndarray:
        """The drives' torque limit at joint speeds qd (n,): the speed-dependent curve, 0 beyond top speed."""
        out = np.empty(self.n)
        K.torque_limits(np.asarray(qd, float), self._speed, self._torque, self._npts, self._slope, self.top_speed, out)
        return out

    def curve_tables(self):
        """(speed, torque, npts, slope, top_speed): the drives' curves as the kernels take them
        (rows padded with inf speeds; slope of each last segment)."""
        return self._speed, self._torque, self._npts, self._slope, self.top_speed

    def max_step(self, torque_rate, h) -> np.ndarray:
        """Largest change of the applied torque in a sub-step of h seconds (inf: no slew limit)."""
        if torque_rate is None:
            return np.full(self.n, math.inf)
        return torque_rate * self.peak * h

    def drive(self, tau_cmd, qd, previous=None, torque_rate=None, h=None):
        """(applied torque, clipped per joint) of a command at joint speeds qd; with torque_rate,
        slewed from `previous` (the applied torque of the sub-step before) over h seconds first."""
        cmd = np.asarray(tau_cmd, float)
        prev = cmd.copy() if previous is None else np.asarray(previous, float)
        step = self.max_step(torque_rate, h if h is not None else 0.0)
        applied, limit = np.empty(self.n), np.empty(self.n)
        clipped, first, over = (np.zeros(self.n, np.bool_) for _ in range(3))
        K.drive(cmd, np.asarray(qd, float), prev, self._speed, self._torque, self._npts, self._slope, self.top_speed,
                step, True, applied, limit, clipped, first, over, np.zeros(self.n))
        return applied, clipped

    def acceleration(self, q, qd, tau) -> np.ndarray:
        """qdd = ABA(q, qd, tau - friction(qd)): the plant's response to the applied torque tau."""
        q, qd = np.asarray(q, float), np.asarray(qd, float)
        return np.array(pin.aba(self.model, self.data, q, qd, np.asarray(tau, float) - self.friction(qd)))

    def step(self, q, qd, tau, h):
        """One RK4 step of h seconds under the constant applied torque tau: (q, qd) after it."""
        q, qd = np.array(q, float), np.array(qd, float)
        rk = RK4(self)
        rk.step(q, qd, np.asarray(tau, float), h)
        return q, qd

    def mass_matrix(self, q) -> np.ndarray:
        """M(q), armature included (pinocchio CRBA, symmetrised)."""
        M = np.array(pin.crba(self.model, self.data, np.asarray(q, float)))
        return np.triu(M) + np.triu(M, 1).T

    def stiffness(self, q, extra_damping=None) -> float:
        """The largest rate [1/s] of the velocity dynamics at rest at q: the top generalised
        eigenvalue of (diag(Fv + Fc / v_c + extra_damping), M(q)) (the friction's slope at qd = 0,
        plus a loop's velocity gain closed inside the sub-step). An explicit RK4 step h is stable
        on it for h * rate < 2.785; the simulator asks for at most STABLE_HRATE."""
        c = self.viscous + self.coulomb * self.inv_vc
        if extra_damping is not None:
            c = c + np.asarray(extra_damping, float)
        return float(eigh(np.diag(c), self.mass_matrix(q), eigvals_only=True)[-1])


class RK4:
    """The classical fixed-step RK4 on (q, qd) under a constant applied torque, in place, with
    preallocated stage buffers and one pinocchio Data (the plant's)."""

    def __init__(self, plant: Plant):
        self.p = plant
        n = plant.n
        self.q2, self.v2, self.q3, self.v3, self.q4, self.v4 = (np.empty(n) for _ in range(6))
        self.tau = np.empty(n)
        self.zero = np.zeros(n)
        self.a1 = np.zeros(n)

    def step(self, q, v, u, h):
        """Advance q, v (modified in place) by h; returns the acceleration at the start (a1)."""
        p = self.p
        model, data, aba = p.model, p.data, pin.aba
        fv, fc, ivc = p.viscous, p.coulomb, p.inv_vc
        st, tau = K.stage, self.tau
        q2, v2, q3, v3, q4, v4 = self.q2, self.v2, self.q3, self.v3, self.q4, self.v4
        h2 = 0.5 * h
        st(q, v, self.zero, self.zero, 0.0, u, fv, fc, ivc, q2, v2, tau)
        a1 = aba(model, data, q, v, tau)
        st(q, v, v, a1, h2, u, fv, fc, ivc, q2, v2, tau)
        a2 = aba(model, data, q2, v2, tau)
        st(q, v, v2, a2, h2, u, fv, fc, ivc, q3, v3, tau)
        a3 = aba(model, data, q3, v3, tau)
        st(q, v, v3, a3, h, u, fv, fc, ivc, q4, v4, tau)
        a4 = aba(model, data, q4, v4, tau)
        K.combine(q, v, v2, v3, v4, a1, a2, a3, a4, h / 6.0)
        return a1
