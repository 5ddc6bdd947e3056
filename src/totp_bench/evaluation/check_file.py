"""`totp-bench check`: the independent checker on a trajectory file, made by this toolkit or
another tool. Either file of a run:
  - trajectory.csv: one row per grid point (at least the columns s and sd, s increasing from 0
    to 1); checked at the grid points and at the controller rate in between (checker.check_profile);
  - trajectory_<rate>hz.csv: one row per controller sample (columns t, s, sd, sdd at least, t
    uniformly spaced from 0 but for the last step); each sample checked as given (checker.check_samples).
The kind is the header's; without a header it is told from the content: a t column uniformly
spaced (to 1e-9) with an sdd column is a controller-rate file.

The header ('#' lines, trajectory.py) names the robot, path, limits and scheme the file was made
for: they are the check's defaults (check_setup.py), and an option that contradicts them is refused.
Every input is checked before the IK, and the file's q columns, when it has them (all joints'),
are then held to the path's IK at the file's s (Q_TOL): a file made for another robot or path
is refused, naming the row and joint, not checked on a motion it does not describe. "Row N" in
every message is line N of the file."""

import csv
import io
import re
from pathlib import Path

import numpy as np
import pandas as pd

from ..errors import TotpError
from ..locations import open_regular
from ..problem.scenario import MAX_POINTS
from .checker import MAX_SAMPLES, check_profile, check_samples, snap_junctions
from .metrics import execution_time, segment_times
from .check_setup import resolve_setup
from .trajectory import joint_types, parse_header

Q_TOL = 1e-6    # the file's q against the path's IK at its s [rad, or m for a prismatic joint]
T_RTOL = 1e-6   # the t of a grid file against the times of (s, sd): CSV round-off is far below this
T0_TOL = 1e-9   # a controller-rate file's first t [s]
JOINT_COLUMN = re.compile(r"(q|qd|qdd|tau|tau_max)_(\d+)")


class TrajectoryFile:
    """A trajectory file read: its rows (df), its header ({} if none), and the file line of its
    first data row (row(i) is the line of row i)."""

    def __init__(self, path, df, header, first_line):
        self.path, self.df, self.header, self.first_line = path, df, header, first_line

    def row(self, i) -> int:
        return int(i) + self.first_line

    def error(self, text, i=None):
        return TotpError(f"{self.path}: " + (f"row {self.row(i)}: " if i is not None else "") + text)

    def column(self, name):
        return pd.to_numeric(self.df[name], errors="coerce").to_numpy(float)

    def finite(self, name):
        a = self.column(name)
        bad = np.nonzero(~np.isfinite(a))[0]
        if bad.size:
            raise self.error(f"column '{name}' is not a finite number", bad[0])
        return a


def _open_error(path, exc):
    if isinstance(exc, FileNotFoundError):
        return TotpError(f"{path}: file not found")
    if isinstance(exc, IsADirectoryError):
        return TotpError(f"{path}: a folder, not a trajectory file")
    if isinstance(exc, (pd.errors.ParserError, pd.errors.EmptyDataError, UnicodeDecodeError, csv.Error)):
        return TotpError(f"{path}: not a CSV file ({' '.join(str(exc).split())})")
    return TotpError(f"{path}: cannot be read ({exc.strerror})")


def read_file(path) -> TrajectoryFile:
    """The file read, header and columns checked, its rows counted before they are parsed (at
    most MAX_SAMPLES)."""
    path = Path(path)
    comments, names, rows, names_line = [], None, 0, 0
    try:   # opened once (open_regular: a FIFO is refused, never waited on), read twice
        with open_regular(path, what="trajectory file") as raw, io.TextIOWrapper(raw, encoding="utf-8",
                                                                                newline="") as fh:
            for number, line in enumerate(fh, start=1):
                if names is None:
                    if line.startswith("#"):
                        comments.append(line[1:].strip())
                    elif line.strip():
                        names, names_line = next(csv.reader([line])), number
                elif line.strip() and not line.startswith("#"):
                    rows += 1
                    if rows > MAX_SAMPLES:
                        raise TotpError(f"{path}: more than {MAX_SAMPLES} rows (the most the checker takes)")
            fh.seek(0)
            df = pd.read_csv(fh, comment="#")
    except (OSError, pd.errors.ParserError, pd.errors.EmptyDataError, UnicodeDecodeError, csv.Error) as exc:
        raise _open_error(path, exc) from None
    if names is None:
        raise TotpError(f"{path}: not a CSV file (no column names)")
    seen = {}
    for i, name in enumerate(names):
        if name in seen:
            raise TotpError(f"{path}: column '{name}' appears twice (columns {seen[name] + 1} and {i + 1})")
        seen[name] = i
    return TrajectoryFile(path, df, parse_header(comments), names_line + 1)


def is_controller_file(df) -> bool:
    """A trajectory at the controller rate: t uniformly spaced but for the last step, and sdd."""
    if not {"t", "s", "sd", "sdd"} <= set(map(str, df.columns)) or len(df) < 4:
        return False
    t = pd.to_numeric(df["t"], errors="coerce").to_numpy(float)
    dt = np.diff(t)
    if not np.all(np.isfinite(dt)) or dt[0] <= 0:
        return False
    return bool(np.all(np.abs(dt[:-1] - dt[0]) <= 1e-9 * max(dt[0], 1e-300)) and 0 < dt[-1] <= dt[0] * (1 + 1e-9))


def file_kind(f: TrajectoryFile) -> str:
    """"samples" (controller rate) or "grid", the header's when it says; rows within the bound."""
    looks = "samples" if is_controller_file(f.df) else "grid"
    kind = f.header.get("kind", looks)
    if kind not in ("grid", "samples"):
        raise f.error(f"header: kind {kind!r}: expected grid or samples")
    if kind == "samples" and looks != "samples":
        raise f.error("header: kind samples, but the rows are not a controller-rate file (t uniformly spaced, sdd)")
    rows = f.header.get("rows")
    if rows is not None and rows != str(len(f.df)):
        raise f.error(f"header: rows {rows}, but the file has {len(f.df)} rows (cut short or edited)")
    if kind == "grid" and len(f.df) > MAX_POINTS:
        raise f.error(f"{len(f.df)} rows: a grid file takes at most {MAX_POINTS} points (an IK solve each)")
    return kind


def read_profile(path):
    f = read_file(path)
    return _profile(f)


def _profile(f: TrajectoryFile):
    for col in ("s", "sd"):
        if col not in f.df.columns:
            raise f.error(f"missing column '{col}' (have: {', '.join(map(str, f.df.columns))})")
    if len(f.df) < 2:
        raise f.error("needs at least two rows")
    s, sd = f.finite("s"), f.finite("sd")
    if abs(s[0]) > 1e-9 or abs(s[-1] - 1) > 1e-9:
        raise f.error(f"s must run from 0 to 1 (got {s[0]:g} .. {s[-1]:g})")
    bad = np.nonzero(np.diff(s) <= 0)[0]
    if bad.size:
        raise f.error("s must increase strictly", bad[0] + 1)
    bad = np.nonzero(sd < 0)[0]
    if bad.size:
        raise f.error("sd must be >= 0", bad[0])
    if np.any(sd[:-1] + sd[1:] <= 0):
        k = int(np.nonzero(sd[:-1] + sd[1:] <= 0)[0][0])
        raise TotpError(f"{f.path}: rows {f.row(k)}-{f.row(k + 1)}: the profile stands still (sd = 0 twice in a row)")
    return s, sd


def _check_times(f: TrajectoryFile, s, sd):
    """A grid file's t column, when it has one, must increase and match the times implied by
    (s, sd) (sum of 2 Delta_k / (sd_k + sd_{k+1})) within T_RTOL of T: else the file is not what
    it says, and the error names the first row at fault."""
    t = f.finite("t")
    back = np.nonzero(np.diff(t) < 0)[0]
    if back.size:
        raise f.error(f"t runs backwards ({t[back[0] + 1]:.9g} s after {t[back[0]]:.9g} s)", back[0] + 1)
    implied = np.concatenate([[0.0], np.cumsum(segment_times(s, sd))])
    off = np.abs(t - implied) > T_RTOL * max(implied[-1], 1e-12)
    if off.any():
        k = int(np.nonzero(off)[0][0])
        raise f.error(f"t = {t[k]:.9g} s, but (s, sd) imply {implied[k]:.9g} s", k)


def _samples(f: TrajectoryFile):
    s, sd = _profile(f)
    t, sdd = f.finite("t"), f.finite("sdd")
    if abs(t[0]) > T0_TOL:
        raise f.error(f"t = {t[0]:.9g} s: a trajectory starts at t = 0", 0)
    return t, s, sd, sdd


def joint_columns(f: TrajectoryFile, robot):
    """The q columns (q_1..q_n) when the file has them, else None; every family of joint columns
    the file has (q, qd, qdd, tau, tau_max) must name exactly the robot's n joints."""
    fam = {}
    for name in map(str, f.df.columns):
        m = JOINT_COLUMN.fullmatch(name)
        if m:
            fam.setdefault(m.group(1), set()).add(int(m.group(2)))
    n = robot.nq
    for family in ("q", "qd", "qdd", "tau", "tau_max"):
        have = fam.get(family)
        if have is None:
            continue
        extra = sorted(have - set(range(1, n + 1)))
        if extra:
            raise f.error(f"column '{family}_{extra[0]}': robot {robot.name} has {n} joints")
        missing = [f"{family}_{j}" for j in range(1, n + 1) if j not in have]
        if missing:
            raise f.error(f"columns {family}_* of {len(have)} joints, robot {robot.name} has {n}: missing "
                          f"{', '.join(missing)}")
    return [f"q_{j}" for j in range(1, n + 1)] if "q" in fam else None


def compare_q(f: TrajectoryFile, qcols, s, q_path, robot, path_name):
    """The file's q against the path's IK at its s: the first row beyond Q_TOL, its worst joint."""
    q = np.column_stack([f.finite(c) for c in qcols])
    off = np.abs(q - q_path)
    bad = np.nonzero(off.max(axis=1) > Q_TOL)[0]
    if bad.size:
        i = int(bad[0])
        j = int(np.argmax(off[i]))
        unit = "m" if joint_types(robot)[j] == "prismatic" else "rad"
        raise f.error(f"q_{j + 1} = {q[i, j]:.6g} {unit}, but the path's IK at s = {s[i]:.6g} gives "
                      f"{q_path[i, j]:.6g} (off by {off[i, j]:.3g} {unit}, more than {Q_TOL:g}): not a trajectory of "
                      f"robot {robot.name} on path {path_name}", i)
    return f"q: every row within {Q_TOL:g} rad of the path's IK (max {off.max(initial=0.0):.2g})"


def check_trajectory_file(path, robot=None, path_file=None, torque=None, friction=None, rate=None, scheme=None,
                          tolerance=None):
    """(CheckReport, info) of either kind of trajectory file (module docstring); None = the
    header's value, else the default (check_setup.py). info: kind, points, execution_time, rate,
    q_note, setup."""
    f = read_file(path)
    kind = file_kind(f)
    if kind == "samples":
        t, s, sd, sdd = _samples(f)
    else:
        s, sd = _profile(f)
        if "t" in f.df.columns:
            _check_times(f, s, sd)
    setup = resolve_setup(f, kind, robot, path_file, torque, friction, rate, scheme, tolerance,
                          sample_rate=1.0 / float(np.median(np.diff(t))) if kind == "samples" else None)
    rb, jp = setup.robot, setup.path
    qcols = joint_columns(f, rb)
    s_ik = np.clip(s, 0.0, 1.0) if kind == "samples" else snap_junctions(jp, s)
    states = jp.evaluate(s_ik)
    q_note = (compare_q(f, qcols, s, states[0], rb, jp.name) if qcols else
              "q: the file has no q columns; the joint path is the path's IK (nothing to compare)")
    info = {"kind": kind, "points": len(s), "q_note": q_note, "setup": setup}
    if kind == "samples":
        rep = check_samples(rb, jp, t, s, sd, sdd, setup.torque, setup.friction, states=states)
        return rep, {**info, "execution_time": float(t[-1]), "rate": rep.rate}
    rep = check_profile(rb, jp, s, sd, setup.torque, setup.friction, rate=setup.rate, scheme=setup.scheme,
                        grid_states=states)
    return rep, {**info, "execution_time": execution_time(s, sd), "rate": setup.rate}
