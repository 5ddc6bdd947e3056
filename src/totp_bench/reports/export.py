"""The controller-rate file of a run in the format a controller takes (run --format, --export-rate):

- csv: the columns of trajectory.csv (t, s, sd, sdd, q_j, qd_j, qdd_j, tau_j, tau_max_j) after the
  '#' header of evaluation/trajectory.py (robot, path, units, joint names); pandas reads it with
  `pd.read_csv(f, comment="#")`;
- json: a ROS `trajectory_msgs/JointTrajectory` message (header {stamp, frame_id}, joint_names,
  points [{positions, velocities, accelerations, effort, time_from_start {sec, nanosec}}]),
  plus a "totp_bench" key holding the header fields (robot, path, scheme, solver, status, rates,
  units);
- ros-yaml: the same message as YAML (the layout `ros2 topic echo` prints and a launch file or
  `ros2 topic pub` loads), the header fields as '#' comment lines above it.

The message's header.stamp is zero (ROS: start the trajectory on receipt) and frame_id empty (a
joint trajectory needs none). Positions are in rad (m for a prismatic joint), efforts in N m (N):
the units of the CSV. Floats are written as Python's repr, so they read back bit for bit."""

import json
import math

import numpy as np

from ..errors import TotpError

EXPORT_FORMATS = ("csv", "json", "ros-yaml")
SUFFIXES = {"csv": ".csv", "json": ".json", "ros-yaml": ".yaml"}


def check_format(fmt: str) -> str:
    if fmt not in EXPORT_FORMATS:
        raise TotpError(f"export format {fmt!r} (--format): expected one of {', '.join(EXPORT_FORMATS)}")
    return fmt


def export_name(rate: float, fmt: str) -> str:
    """trajectory_1000hz.csv, trajectory_250hz.json, trajectory_500hz.yaml."""
    from ..evaluation.trajectory import controller_name   # here: the CLI imports this module for its choices
    return controller_name(rate)[:-len(".csv")] + SUFFIXES[check_format(fmt)]


def time_from_start(t: float) -> dict:
    """builtin_interfaces/Duration of t seconds: whole seconds and nanoseconds (rounded; 1e9
    carried into the seconds)."""
    sec = math.floor(t)
    nsec = int(round((t - sec) * 1e9))
    if nsec >= 1_000_000_000:
        sec, nsec = sec + 1, nsec - 1_000_000_000
    return {"sec": int(sec), "nanosec": nsec}


def joint_trajectory(tr, joint_names) -> dict:
    """The JointTrajectory message of the samples tr (evaluation.trajectory.Trajectory)."""
    def floats(row):
        return [float(v) for v in np.asarray(row, float)]
    points = [{"positions": floats(tr.q[k]), "velocities": floats(tr.qd[k]), "accelerations": floats(tr.qdd[k]),
               "effort": floats(tr.tau[k]), "time_from_start": time_from_start(float(tr.t[k]))}
              for k in range(len(tr.t))]
    return {"header": {"stamp": {"sec": 0, "nanosec": 0}, "frame_id": ""},
            "joint_names": list(joint_names), "points": points}


def export_text(tr, joint_names, fields: dict, fmt: str) -> str:
    """The json or ros-yaml text of the samples, `fields` the header (HEADER_KEYS: robot, path,
    units, ...)."""
    msg = joint_trajectory(tr, joint_names)
    if fmt == "json":
        return json.dumps({**msg, "totp_bench": {k: str(v) for k, v in fields.items()}}, indent=1) + "\n"
    if fmt == "ros-yaml":
        import yaml
        head = "".join(f"# {k}: {' '.join(str(v).split())}\n" for k, v in fields.items())
        return f"# totp-bench trajectory: trajectory_msgs/JointTrajectory\n{head}" + \
            yaml.dump(msg, Dumper=getattr(yaml, "CSafeDumper", yaml.SafeDumper), sort_keys=False,
                      default_flow_style=None, width=1 << 16)    # libyaml's emitter when there: 10x faster
    raise TotpError(f"export_text: format {fmt!r} is written as CSV")
