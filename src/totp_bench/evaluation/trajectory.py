"""A solution's trajectory at its grid points, in time and joint space (the rows of
trajectory.csv): t, s, sd, sdd, q, qd, qdd, tau, tau_max.

sdd on row k is u_k, the acceleration of the segment that starts at s_k (the one the constraints
were imposed with); qdd, tau and tau_max on row k follow from it. The last row has no segment
ahead: the trajectory is at rest there (sd = 0, sdd = 0), so it carries the holding torque the
robot really has at its end. The final segment's own arrival (u_{N-2} at s = 1) is the far end of
that segment: the checker holds it (checker.py, segment ends), not this table."""

from dataclasses import dataclass

import numpy as np

from .metrics import segment_times


@dataclass
class Trajectory:
    t: np.ndarray
    s: np.ndarray
    sd: np.ndarray
    sdd: np.ndarray
    q: np.ndarray
    qd: np.ndarray
    qdd: np.ndarray
    tau: np.ndarray
    tau_max: np.ndarray


def trajectory(problem, s, sd) -> Trajectory:
    s, sd = np.asarray(s, float), np.asarray(sd, float)
    u = np.diff(sd**2) / (2.0 * np.diff(s))
    sdd = np.concatenate([u, [0.0]])
    t = np.concatenate([[0.0], np.cumsum(segment_times(s, sd))])
    q, qp, qpp = problem.q, problem.qp, problem.qpp
    qd = qp * sd[:, None] + 0.0  # + 0.0: no negative zeros in the CSV
    qdd = qp * sdd[:, None] + qpp * (sd**2)[:, None]
    robot = problem.robot
    tau = np.array([robot.inverse_dynamics(q[k], qd[k], qdd[k], problem.friction, direction=qp[k])
                    for k in range(s.size)])
    return Trajectory(t, s, sd, sdd, q, qd, qdd, tau, robot.torque_limits(qd, problem.torque))


def trajectory_columns(n: int):
    cols = ["t", "s", "sd", "sdd"]
    for name in ("q", "qd", "qdd", "tau", "tau_max"):
        cols += [f"{name}_{j + 1}" for j in range(n)]
    return cols


def trajectory_table(tr: Trajectory) -> np.ndarray:
    return np.column_stack([tr.t, tr.s, tr.sd, tr.sdd, tr.q, tr.qd, tr.qdd, tr.tau, tr.tau_max])


def controller_name(rate: float) -> str:
    """File name of the trajectory at the controller rate: trajectory_1000hz.csv at 1 kHz."""
    return f"trajectory_{rate:g}hz.csv".replace(".0hz", "hz")


def controller_table(samples) -> np.ndarray:
    """The rows of trajectory_<rate>hz.csv from the checker's controller-rate samples (in time
    order): the columns of trajectory.csv (trajectory_table)."""
    o = np.argsort(samples.t, kind="stable")
    return trajectory_table(Trajectory(*(getattr(samples, f)[o] for f in Trajectory.__dataclass_fields__)))
