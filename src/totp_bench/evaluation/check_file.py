"""`totp-bench check`: the independent checker on a trajectory file, made by this toolkit or
another tool. Either file of a run:
  - trajectory.csv: one row per grid point (at least the columns s and sd, s increasing from 0
    to 1); checked at the grid points and at the controller rate in between (checker.check_profile);
  - trajectory_<rate>hz.csv: one row per controller sample (columns t, s, sd, sdd at least, t
    uniformly spaced but for the last step); each sample checked as given (checker.check_samples).
The kind is told from the content: a t column uniformly spaced (to 1e-9) with an sdd column is a
controller-rate file."""

from pathlib import Path

import numpy as np
import pandas as pd

from ..errors import TotpError
from ..model.robot_file import load_robot
from ..problem.scenario import load_scenario_path
from .checker import check_profile, check_samples
from .metrics import execution_time, segment_times


def _read(path):
    path = Path(path)
    try:
        df = pd.read_csv(path)
    except FileNotFoundError:
        raise TotpError(f"{path}: file not found") from None
    except (pd.errors.ParserError, pd.errors.EmptyDataError, UnicodeDecodeError) as exc:
        raise TotpError(f"{path}: not a CSV file ({' '.join(str(exc).split())})") from None
    except IsADirectoryError:
        raise TotpError(f"{path}: a folder, not a trajectory file") from None
    except OSError as exc:
        raise TotpError(f"{path}: cannot be read ({exc.strerror})") from None
    return path, df


def is_controller_file(df) -> bool:
    """A trajectory at the controller rate: t uniformly spaced but for the last step, and sdd."""
    if not {"t", "s", "sd", "sdd"} <= set(map(str, df.columns)) or len(df) < 4:
        return False
    t = pd.to_numeric(df["t"], errors="coerce").to_numpy(float)
    dt = np.diff(t)
    if not np.all(np.isfinite(dt)) or dt[0] <= 0:
        return False
    return bool(np.all(np.abs(dt[:-1] - dt[0]) <= 1e-9 * max(dt[0], 1e-300)) and 0 < dt[-1] <= dt[0] * (1 + 1e-9))


def read_profile(path):
    path, df = _read(path)
    return _profile(path, df)


def _profile(path, df):
    for col in ("s", "sd"):
        if col not in df.columns:
            raise TotpError(f"{path}: missing column '{col}' (have: {', '.join(map(str, df.columns))})")
    s = pd.to_numeric(df["s"], errors="coerce").to_numpy(float)
    sd = pd.to_numeric(df["sd"], errors="coerce").to_numpy(float)
    if len(s) < 2:
        raise TotpError(f"{path}: needs at least two rows")
    for name, arr in (("s", s), ("sd", sd)):
        bad = np.nonzero(~np.isfinite(arr))[0]
        if bad.size:
            raise TotpError(f"{path}: row {bad[0] + 2}: column '{name}' is not a finite number")
    if abs(s[0]) > 1e-9 or abs(s[-1] - 1) > 1e-9:
        raise TotpError(f"{path}: s must run from 0 to 1 (got {s[0]:g} .. {s[-1]:g})")
    bad = np.nonzero(np.diff(s) <= 0)[0]
    if bad.size:
        raise TotpError(f"{path}: row {bad[0] + 3}: s must increase strictly")
    bad = np.nonzero(sd < 0)[0]
    if bad.size:
        raise TotpError(f"{path}: row {bad[0] + 2}: sd must be >= 0")
    if np.any(sd[:-1] + sd[1:] <= 0):
        k = int(np.nonzero(sd[:-1] + sd[1:] <= 0)[0][0])
        raise TotpError(f"{path}: rows {k + 2}-{k + 3}: the profile stands still (sd = 0 twice in a row)")
    if "t" in df.columns and not is_controller_file(df):
        _check_times(path, df, s, sd)
    return s, sd


T_RTOL = 1e-6   # the t of a grid file against the times of (s, sd): CSV round-off is far below this


def _check_times(path, df, s, sd):
    """A grid file's t column, when it has one, must increase and match the times implied by
    (s, sd) (sum of 2 Delta_k / (sd_k + sd_{k+1})) within T_RTOL of T: else the file is not what
    it says, and the error names the first row at fault."""
    t = pd.to_numeric(df["t"], errors="coerce").to_numpy(float)
    bad = np.nonzero(~np.isfinite(t))[0]
    if bad.size:
        raise TotpError(f"{path}: row {bad[0] + 2}: column 't' is not a finite number")
    back = np.nonzero(np.diff(t) < 0)[0]
    if back.size:
        raise TotpError(f"{path}: row {back[0] + 3}: t runs backwards ({t[back[0] + 1]:.9g} s after {t[back[0]]:.9g} s)")
    implied = np.concatenate([[0.0], np.cumsum(segment_times(s, sd))])
    off = np.abs(t - implied) > T_RTOL * max(implied[-1], 1e-12)
    if off.any():
        k = int(np.nonzero(off)[0][0])
        raise TotpError(f"{path}: row {k + 2}: t = {t[k]:.9g} s, but (s, sd) imply {implied[k]:.9g} s")


def _samples(path, df):
    s, sd = _profile(path, df)
    t = pd.to_numeric(df["t"], errors="coerce").to_numpy(float)
    sdd = pd.to_numeric(df["sdd"], errors="coerce").to_numpy(float)
    bad = np.nonzero(~np.isfinite(sdd))[0]
    if bad.size:
        raise TotpError(f"{path}: row {bad[0] + 2}: column 'sdd' is not a finite number")
    return t, s, sd, sdd


def check_trajectory_file(path, robot="gsk_rb03a1", path_file=None, torque="speed-dependent", friction="full",
                          rate=1000.0, scheme="collocation"):
    """(CheckReport, info) of either kind of trajectory file (module docstring)."""
    path, df = _read(path)
    rb = load_robot(robot)
    jp = load_scenario_path(rb, path_file)
    if is_controller_file(df):
        t, s, sd, sdd = _samples(path, df)
        rep = check_samples(rb, jp, t, s, sd, sdd, torque, friction)
        return rep, {"kind": "samples", "points": len(s), "execution_time": float(t[-1]), "rate": rep.rate}
    s, sd = _profile(path, df)
    rep = check_profile(rb, jp, s, sd, torque, friction, rate=rate, scheme=scheme)
    return rep, {"kind": "grid", "points": len(s), "execution_time": execution_time(s, sd), "rate": rate}
