"""A solution's trajectory at its grid points, in time and joint space (the rows of
trajectory.csv): t, s, sd, sdd, q, qd, qdd, tau, tau_max; and the header of the trajectory files.

sdd on row k is u_k, the acceleration of the segment that starts at s_k (the one the constraints
were imposed with); qdd, tau and tau_max on row k follow from it, and so does the Coulomb
friction: a row is the state the segment ahead starts from. At a velocity reversal (q'_j = 0 at
the point) the sign is that of the motion ahead, problem.models.friction_signs (the sign the problem's g
and the checker's segment starts use), not the dead band's 0. The last row has no segment ahead:
the trajectory is at rest there (sd = 0, sdd = 0), so it carries the holding torque the robot
really has at its end. The final segment's own arrival (u_{N-2} at s = 1) is the far end of that
segment: the checker holds it (checker.py, segment ends), not this table.

Header: both trajectory files start with '#' comment lines, `# key: value`, that say what made
them (HEADER_KEYS: robot, path, limits, scheme, points, solver, rate, tolerance, joints, units);
pandas reads the files with `comment="#"`, and `totp-bench check` uses the header
(check_file.py). Files without a header (older files, other tools) are read as before."""

from dataclasses import dataclass

import numpy as np

from ..problem.models import friction_signs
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
    ahead = friction_signs(qp, qpp)   # the Coulomb sign of the segment leaving each point
    tau = np.array([robot.inverse_dynamics(q[k], qd[k], qdd[k], problem.friction, direction=ahead[k])
                    for k in range(s.size)])
    return Trajectory(t, s, sd, sdd, q, qd, qdd, tau, robot.torque_limits(qd, problem.torque))


EXACT_COLUMNS = ("t", "s", "sd")   # written to 17 digits in the trajectory files (atomic.frame_text)


def exact_columns(n: int, kind: str):
    """The columns written to 17 digits: t, s and sd of every trajectory file (a check re-integrates
    them), and in trajectory.csv (kind "grid") the joint states too, so that the grid file reads back
    bit for bit (TimedTrajectory at the grid times equals it to round-off). The controller-rate file
    keeps 10 digits for q, qd and qdd (well below any encoder's resolution; a smaller file)."""
    if kind != "grid":
        return EXACT_COLUMNS
    return EXACT_COLUMNS + tuple(f"{name}_{j + 1}" for name in ("q", "qd", "qdd") for j in range(n))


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


def controller_samples(samples) -> Trajectory:
    """The checker's controller-rate samples as a Trajectory, in time order."""
    o = np.argsort(samples.t, kind="stable")
    return Trajectory(*(getattr(samples, f)[o] for f in Trajectory.__dataclass_fields__))


def controller_table(samples) -> np.ndarray:
    """The rows of trajectory_<rate>hz.csv from the checker's controller-rate samples (in time
    order): the columns of trajectory.csv (trajectory_table)."""
    return trajectory_table(controller_samples(samples))


# --- the header of trajectory.csv and trajectory_<rate>hz.csv --------------------------------------
HEADER_TITLE = "totp-bench trajectory"
HEADER_KEYS = ("kind", "robot", "robot_folder", "path", "path_file", "torque", "friction", "scheme",
               "discretisation", "points", "initial_points", "solver", "status", "rate_hz", "check_rate_hz",
               "tolerance_pct", "certified", "rows", "joints", "joint_types", "units", "version")
UNITS = ("t s, s 1 (path parameter), sd 1/s, sdd 1/s^2; revolute joints: q rad, qd rad/s, qdd rad/s^2, "
         "tau and tau_max N m; prismatic joints: q m, qd m/s, qdd m/s^2, tau and tau_max N")


def joint_types(robot):
    """'revolute' or 'prismatic' per joint (the robot files take 1-DoF chains of either)."""
    m = robot.model
    return ["prismatic" if "P" in m.joints[i].shortname().replace("JointModel", "") else "revolute"
            for i in range(1, m.njoints)]


def header_lines(fields: dict):
    """The comment lines of a trajectory file: a title, then `key: value` in HEADER_KEYS order."""
    unknown = set(fields) - set(HEADER_KEYS)
    if unknown:
        raise ValueError(f"unknown header keys {sorted(unknown)}")
    lines = [HEADER_TITLE]
    for key in HEADER_KEYS:
        if key in fields:
            value = " ".join(str(fields[key]).split())   # one line each, whatever a name holds
            lines.append(f"{key}: {value}")
    return lines


def parse_header(lines) -> dict:
    """{key: value} of the comment lines (without their '#'); {} when they are not a totp-bench
    header. Unknown keys are kept (a newer file), lines without ': ' ignored."""
    lines = [ln.strip() for ln in lines]
    if not lines or lines[0] != HEADER_TITLE:
        return {}
    out = {}
    for ln in lines[1:]:
        key, sep, value = ln.partition(": ")
        if sep:
            out[key.strip()] = value.strip()
    return out
