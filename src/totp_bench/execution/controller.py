"""The controller: its gains, its setpoints at every control instant, and its law.

Laws (ExecutionSettings.mode), w = 2 pi bandwidth, zeta = damping, e = q_ref - q:
- "pd": tau_cmd = tau_ff + Kp e + Kd e', decentralised, Kp_j = J_j w^2, Kd_j = 2 zeta J_j w, with
  J_j the nominal reflected inertia: the diagonal of the NOMINAL robot's mass matrix M(q) at the
  trajectory start (pinocchio CRBA, armature included) - a fixed-gain drive tuned once on the
  robot at its start pose, as an industrial drive is.
- "computed-torque": tau_cmd = M_nom(q) (qdd_ref + w^2 e + 2 zeta w e') + nle_nom(q, qd) +
  friction_nom(qd), all of the NOMINAL model (the planning robot) at the measured state, computed
  as one pinocchio rnea(q, qd, a_cmd) plus the nominal friction in the plant's form
  Fv qd + Fc tanh(qd / v_c) (the controller's model of it); tau_ff is not used.

Setpoints (ExecutionSettings.setpoints):
- "hold": at each tick t_k the controller samples the state and computes tau_cmd from the
  reference row of t_k; the drive holds that command until the next tick (zero-order hold).
- "interpolate": the drive interpolates q_ref, qd_ref, qdd_ref and tau_ff linearly between the
  rows (at their own times; the motion controller streams the planned trajectory a period ahead,
  as a drive's interpolation in cyclic synchronous position mode does, so there is no period of
  delay) and closes its loop at every integrator sub-step.
From T on both hold the final setpoint: q_end (the reference's final sample), qd = qdd = 0, and
the hold torque (ExecutionSettings.hold_torque: the nominal gravity torque at q_end by default;
the final sample's tau carries the last segment's deceleration, -280 N m on joint 1 of the
reference case, which held at rest would push the arm off its end)."""

import math
from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from . import _kernels as K
from .reference import Reference
from .settings import ExecutionSettings


@dataclass(frozen=True)
class Gains:
    kp: np.ndarray        # (n,) position gain: N m/rad (pd) or 1/s^2 (computed torque)
    kd: np.ndarray        # (n,) velocity gain: N m s/rad (pd) or 1/s (computed torque)
    inertia: np.ndarray   # (n,) J_j the pd gains are tuned on (ones for computed torque)


def nominal_inertia(nominal, q0) -> np.ndarray:
    """J_j: the diagonal of the nominal robot's M(q0), armature included (pinocchio CRBA)."""
    data = nominal.model.createData()
    return np.array(np.diag(pin.crba(nominal.model, data, np.asarray(q0, float))), float)


def gains(nominal, q0, settings: ExecutionSettings) -> Gains:
    w = 2.0 * math.pi * settings.bandwidth
    n = nominal.nq
    J = nominal_inertia(nominal, q0) if settings.mode == "pd" else np.ones(n)
    return Gains(J * w * w, 2.0 * settings.damping * J * w, J)


@dataclass
class Setpoints:
    """The setpoint of every control instant (a tick under "hold", a sub-step under
    "interpolate"): rows of q_ref, qd_ref, qdd_ref, tau_ff, and whether the instant lies in the
    motion (t < T) or in the hold after it."""
    time: np.ndarray
    q: np.ndarray
    qd: np.ndarray
    qdd: np.ndarray
    tau_ff: np.ndarray
    motion: np.ndarray


def hold_torque(reference: Reference, nominal, settings: ExecutionSettings) -> np.ndarray:
    if settings.hold_torque == "last":
        return reference.tau_ff[-1].copy()
    return nominal.gravity(reference.q[-1])


def tick_setpoints(reference: Reference, n_ticks: int, tau_hold) -> Setpoints:
    """The setpoints of ticks 0..n_ticks-1 ("hold"): row k for the ticks before T (k < K), the
    final setpoint from then on (module docstring)."""
    K_ = reference.ticks
    n = reference.n
    k = np.arange(n_ticks)
    motion = k < K_
    rows = np.minimum(k, K_ - 1)
    out = []
    for arr, hold in ((reference.q, reference.q[-1]), (reference.qd, np.zeros(n)), (reference.qdd, np.zeros(n)),
                      (reference.tau_ff, tau_hold)):
        a = arr[rows].copy()
        a[~motion] = hold
        out.append(a)
    return Setpoints(k / reference.rate, *out, motion)


def interpolated_setpoints(reference: Reference, times, tau_hold) -> Setpoints:
    """The setpoints at any instants ("interpolate": the sub-steps): the rows interpolated
    linearly at their own times before T, the final setpoint from T on (module docstring)."""
    times = np.asarray(times, float)
    tr = reference.t
    motion = times < reference.T
    n = reference.n
    out = []
    for arr, hold in ((reference.q, reference.q[-1]), (reference.qd, np.zeros(n)), (reference.qdd, np.zeros(n)),
                      (reference.tau_ff, tau_hold)):
        a = np.empty((times.size, n))
        for j in range(n):
            a[:, j] = np.interp(times, tr, arr[:, j])
        a[~motion] = hold
        out.append(a)
    return Setpoints(times, *out, motion)


class Law:
    """tau_cmd of one control instant i at the measured (q, qd), into `out` (the simulator's loop)."""

    def __init__(self, nominal, g: Gains, sp: Setpoints, settings: ExecutionSettings):
        self.sp, self.kp, self.kd = sp, g.kp, g.kd
        self.computed_torque = settings.mode == "computed-torque"
        self.model, self.data = nominal.model, nominal.model.createData()
        self.fv, self.fc = np.array(nominal.viscous, float), np.array(nominal.coulomb, float)
        self.ivc = 1.0 / settings.coulomb_velocity
        self.acc = np.empty(nominal.nq)

    def command(self, i, q, qd, out):
        sp = self.sp
        if not self.computed_torque:
            K.pd(sp.tau_ff[i], sp.q[i], sp.qd[i], q, qd, self.kp, self.kd, out)
            return out
        K.pd(sp.qdd[i], sp.q[i], sp.qd[i], q, qd, self.kp, self.kd, self.acc)
        out[:] = pin.rnea(self.model, self.data, q, qd, self.acc)
        K.add_friction(qd, self.fv, self.fc, self.ivc, out)
        return out
