"""The trajectory of a solved profile as a function of time: q(t), qd(t), qdd(t) and the torque at
any t, exact between grid points under the scheme the problem was solved with (not resampled).

Both constraint schemes (problem/scheme.py) share the time law of the discrete problem (paper
eqs. 16-22): on segment k the path acceleration is constant, u_k = (sd_{k+1}^2 - sd_k^2) /
(2 (s_{k+1} - s_k)), so s(t) is a quadratic in the time since the segment's start (toppra's
ParametrizeConstAccel is the same law). The joint state at s(t) comes from the exact path (IK
again, started from the nearest grid point), as the independent check evaluates it
(evaluation/checker.py), so `trajectory(t)` at the check's sample times gives the rows of
trajectory_<rate>hz.csv and at the grid times those of trajectory.csv.

Sides: every function of t is continuous from the right. At a grid time t_k the state is that of
the segment starting there (its acceleration u_k), as on the rows of trajectory.csv; at t >= T
the robot is at rest at the path's end (sdd = 0: trajectory.csv's last row). `sample(rate)` ends
with the arrival instead (the far end of the last segment, with its u), as the controller-rate
file does: the last command a drive is given is the one of the final approach."""

import numpy as np
import pandas as pd

from ..errors import ProblemError
from .checker import MAX_SAMPLES, REVERSAL_QP, _dynamics, snap_junctions
from .metrics import segment_times
from .trajectory import Trajectory, trajectory_columns

ORDERS = {0: "q", 1: "qd", 2: "qdd"}


class TimedTrajectory:
    """q, qd, qdd and tau of a profile (s_k, sd_k) on a robot and path, at any time.

    >>> traj(0.1)            # q at t = 0.1 s, shape (n,)
    >>> traj(ts, order=1)    # qd at the times ts, shape (len(ts), n)
    >>> traj.torque(ts)      # joint torques (rnea + friction at the actual speed)
    >>> traj.sample(1000.0)  # the rows of trajectory_1000hz.csv
    """

    def __init__(self, robot, path, s, sd, torque="speed-dependent", friction="full", scheme="collocation",
                 grid_states=None, name=""):
        s, sd = np.asarray(s, float), np.asarray(sd, float)
        if s.ndim != 1 or s.shape != sd.shape or s.size < 2:
            raise ProblemError("a trajectory needs s and sd of the same length, at least 2 points")
        dt = segment_times(s, sd)
        if not np.all(np.isfinite(dt)):
            k = int(np.nonzero(~np.isfinite(dt))[0][0])
            raise ProblemError(f"the profile stands still on segment {k} (sd = 0 at both ends): no finite time")
        self.robot, self.path, self.torque_mode, self.friction, self.scheme, self.name = (
            robot, path, torque, friction, scheme, name)
        self.s = snap_junctions(path, s)
        self.sd = sd
        self.u = np.diff(sd**2) / (2.0 * np.diff(self.s))
        self.t_grid = np.concatenate([[0.0], np.cumsum(dt)])
        q, qp, qpp = path.evaluate(self.s) if grid_states is None else (np.asarray(a, float) for a in grid_states)
        self._anchors = (self.s, q, qp, qpp)

    @classmethod
    def of_problem(cls, problem, s, sd, name=""):
        """The trajectory of a profile solved on a DiscreteProblem (its robot, path, limits and
        scheme; the grid points' IK reused when s are the problem's points)."""
        from .checker import known_grid_states
        return cls(problem.robot, problem.path, s, sd, problem.torque, problem.friction, problem.scheme,
                   grid_states=known_grid_states(problem, np.asarray(s, float)), name=name)

    @property
    def duration(self) -> float:
        """T, the execution time [s]."""
        return float(self.t_grid[-1])

    @property
    def joint_names(self):
        return list(self.robot.joint_names)

    def __repr__(self):
        return (f"TimedTrajectory({self.name or 'profile'} on {self.robot.name} / {self.path.name}: "
                f"{self.s.size} points, T = {self.duration:.6g} s, {self.scheme})")

    # --- the time law ----------------------------------------------------------------------------
    def path_state(self, t, arrival_at_end=False):
        """s, sd, sdd at the times t (arrays). arrival_at_end: t = T is the arrival of the last
        segment (its u), not the rest after it."""
        t = np.atleast_1d(np.asarray(t, float))
        if t.size and (not np.all(np.isfinite(t)) or t.min() < 0.0):
            raise ProblemError(f"trajectory times must be finite and >= 0, got {t.min():g}")
        K = self.s.size - 1
        k = np.clip(np.searchsorted(self.t_grid, t, side="right") - 1, 0, K - 1)
        tau = np.minimum(t, self.duration) - self.t_grid[k]
        uk = self.u[k]
        s = np.minimum(self.s[k] + self.sd[k] * tau + 0.5 * uk * tau * tau, self.s[k + 1])
        sd = np.maximum(self.sd[k] + uk * tau, 0.0)
        sdd = uk.copy()
        end = t >= self.duration
        s[end], sd[end] = self.s[-1], self.sd[-1]
        if not arrival_at_end:
            sdd[end] = 0.0
        return s, sd, sdd

    def _joint(self, t, arrival_at_end=False):
        s, sd, sdd = self.path_state(t, arrival_at_end)
        q, qp, qpp = self.path.evaluate(np.clip(s, 0.0, 1.0), anchors=self._anchors)
        qd = qp * sd[:, None] + 0.0   # + 0.0: no negative zeros
        qdd = qp * sdd[:, None] + qpp * (sd**2)[:, None]
        return s, sd, sdd, q, qp, qpp, qd, qdd

    def __call__(self, t, order=0):
        """q (order 0), qd (1) or qdd (2) at t: shape (n,) for a number, (len(t), n) for an array."""
        if order not in ORDERS:
            raise ValueError(f"order must be 0, 1 or 2 (q, qd, qdd), got {order!r}")
        out = self._joint(t)[(3, 6, 7)[order]]
        return out[0] if np.ndim(t) == 0 else out

    def torque(self, t):
        """The joint torques at t: pinocchio rnea with the robot's rotor inertia, plus the
        friction of the problem's mode at the actual joint speed (the independent check's
        dynamics, evaluation/checker.py)."""
        _, _, _, q, qp, qpp, qd, qdd = self._joint(t)
        tau = _dynamics(self.robot, q, qp, qd, qdd, self.torque_mode, self.friction, _ahead(qp, qpp))[0]
        return tau[0] if np.ndim(t) == 0 else tau

    def torque_limits(self, t):
        """The torque limit of the problem's mode at the joint speed at t."""
        qd = self._joint(t)[6]
        lim = self.robot.torque_limits(qd, self.torque_mode).reshape(qd.shape)
        return lim[0] if np.ndim(t) == 0 else lim

    # --- tables ----------------------------------------------------------------------------------
    def sample_times(self, rate: float) -> np.ndarray:
        """0, 1/rate, ... below T, and T: the sample times of the controller-rate file."""
        if not (np.isfinite(rate) and rate > 0):
            raise ProblemError(f"rate {rate!r}: must be a positive number of samples per second")
        if self.duration * rate > MAX_SAMPLES:
            raise ProblemError(f"the trajectory takes {self.duration:.4g} s: more than {MAX_SAMPLES} samples "
                               f"at {rate:g} Hz")
        return np.append(np.arange(0.0, self.duration, 1.0 / rate), self.duration)

    def rows(self, t, arrival_at_end=False) -> Trajectory:
        """The columns of the trajectory files (t, s, sd, sdd, q, qd, qdd, tau, tau_max) at t."""
        t = np.atleast_1d(np.asarray(t, float))
        s, sd, sdd, q, qp, qpp, qd, qdd = self._joint(t, arrival_at_end)
        tau, lim = _dynamics(self.robot, q, qp, qd, qdd, self.torque_mode, self.friction, _ahead(qp, qpp))[:2]
        return Trajectory(t, s, sd, sdd, q, qd, qdd, tau, lim)

    def sample(self, rate: float) -> Trajectory:
        """The trajectory at `rate` Hz (sample_times; the last row the arrival at T)."""
        return self.rows(self.sample_times(rate), arrival_at_end=True)

    def to_dataframe(self, rate: float | None = None) -> pd.DataFrame:
        """A table with the columns of trajectory.csv: at the grid times (rate None; the last row
        at rest), or at `rate` Hz (sample)."""
        tr = self.rows(self.t_grid) if rate is None else self.sample(rate)
        cols = trajectory_columns(self.robot.nq)
        return pd.DataFrame(np.column_stack([tr.t, tr.s, tr.sd, tr.sdd, tr.q, tr.qd, tr.qdd, tr.tau, tr.tau_max]),
                            columns=cols)


def _ahead(qp, qpp):
    """The sign Coulomb friction takes where a joint stands still: that of the motion ahead (right-
    continuous). At a velocity reversal (q'_j = 0 up to the IK's round-off) it is the sign of q'',
    as at the grid points of trajectory.csv (problem.models.friction_signs); elsewhere q'."""
    return np.where(np.abs(qp) <= REVERSAL_QP, qpp, qp)
