"""The arithmetic of the simulator's inner loop in numba (per sub-step: the drive, one RK4 stage
at a time, the PD law), so that a sub-step costs its four pinocchio ABA calls plus a few kernel
calls instead of some fifty small numpy operations (measured on the reference case, 7400
sub-steps: 0.39 s with numpy, 0.23 s with these kernels). No dynamics here: the accelerations
come from pinocchio (plant.py). Plain top-level functions with no default arguments, so that
numba's disk cache hits in every process (solvers/_kernels.py)."""

import math

from numba import njit


@njit(cache=True)
def torque_limits(v, speed, torque, npts, slope, top, out):
    """out[j] = the joint's torque-speed curve at |v_j| (piecewise linear through its npts[j]
    points, continued along its last segment and clipped at 0, as TorqueSpeedCurve), and 0 beyond
    the joint's top speed top[j]."""
    for j in range(v.size):
        w = abs(v[j])
        m = npts[j]
        if w > top[j]:
            out[j] = 0.0
        elif w >= speed[j, m - 1]:
            out[j] = max(torque[j, m - 1] + slope[j] * (w - speed[j, m - 1]), 0.0)
        else:
            i = 0
            while w >= speed[j, i + 1]:
                i += 1
            f = (w - speed[j, i]) / (speed[j, i + 1] - speed[j, i])
            out[j] = max(torque[j, i] + f * (torque[j, i + 1] - torque[j, i]), 0.0)


@njit(cache=True)
def drive(cmd, v, prev, speed, torque, npts, slope, top, max_step, first, applied, limit, clipped, clipped_first,
          overspeed, demand):
    """The drives of one sub-step: the command slewed from the previous applied torque by at most
    max_step[j] (inf: no current-loop limit), then clipped to the torque-speed curve at the
    speed v (limit; 0 beyond the top speed). clipped[j] |= the clip acted (and clipped_first[j] =
    it, on the first sub-step of a tick, first = True); overspeed[j] |= |v_j| > top[j];
    demand[j] = max(demand[j], |cmd_j| / limit_j) where the joint is within its top speed (inf
    where its curve is 0 there and the command is not)."""
    torque_limits(v, speed, torque, npts, slope, top, limit)
    for j in range(cmd.size):
        c = cmd[j]
        d = c - prev[j]
        if d > max_step[j]:
            c = prev[j] + max_step[j]
        elif d < -max_step[j]:
            c = prev[j] - max_step[j]
        lim = limit[j]
        hit = False
        if c > lim:
            applied[j] = lim
            hit = True
        elif c < -lim:
            applied[j] = -lim
            hit = True
        else:
            applied[j] = c
        if hit:
            clipped[j] = True
        if first:
            clipped_first[j] = hit
        if abs(v[j]) > top[j]:
            overspeed[j] = True
        else:
            a = abs(cmd[j])
            r = a / lim if lim > 0.0 else (math.inf if a > 0.0 else 0.0)
            if r > demand[j]:
                demand[j] = r


@njit(cache=True)
def stage(q, v, kq, kv, c, u, fv, fc, ivc, q_out, v_out, tau_out):
    """An RK4 stage's state (q + c kq, v + c kv) and the torque the rigid bodies get there:
    tau_out = u - fv v_out - fc tanh(v_out / v_c) (u the applied torque, the plant's friction)."""
    for j in range(q.size):
        q_out[j] = q[j] + c * kq[j]
        vj = v[j] + c * kv[j]
        v_out[j] = vj
        tau_out[j] = u[j] - fv[j] * vj - fc[j] * math.tanh(vj * ivc)


@njit(cache=True)
def combine(q, v, v2, v3, v4, a1, a2, a3, a4, h6):
    """The RK4 update, in place: q += h/6 (v + 2 v2 + 2 v3 + v4), v += h/6 (a1 + 2 a2 + 2 a3 + a4)."""
    for j in range(q.size):
        q[j] += h6 * (v[j] + 2.0 * (v2[j] + v3[j]) + v4[j])
        v[j] += h6 * (a1[j] + 2.0 * (a2[j] + a3[j]) + a4[j])


@njit(cache=True)
def pd(base, q_ref, v_ref, q, v, kp, kd, out):
    """out = base + kp (q_ref - q) + kd (v_ref - v) (the PD law; with base = qdd_ref and kp = w^2,
    kd = 2 zeta w, the acceleration command of computed torque)."""
    for j in range(q.size):
        out[j] = base[j] + kp[j] * (q_ref[j] - q[j]) + kd[j] * (v_ref[j] - v[j])


@njit(cache=True)
def add_friction(v, fv, fc, ivc, out):
    """out += fv v + fc tanh(v / v_c) (the nominal friction computed torque adds)."""
    for j in range(v.size):
        out[j] += fv[j] * v[j] + fc[j] * math.tanh(v[j] * ivc)
