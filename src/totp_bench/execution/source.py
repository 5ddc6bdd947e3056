"""What `totp-bench execute` executes (docs/execution.md, "From the command line"): a run folder
or a trajectory file, as the reference, with the robot and the path its header names.

- A trajectory_<rate>hz.csv (the controller-rate file of `totp-bench run`): executed as written,
  at its own rate; `--rate` must be that rate (a file cannot be resampled: give its run folder).
- A run folder: its trajectory_<rate>hz.csv; with `--rate` at another rate (or when the run
  wrote none, run --no-check), the reference is rebuilt from the folder's trajectory.csv at that
  rate (default 1000 Hz), as the checker samples a grid profile (checker.check_profile).
- A trajectory.csv given directly: rebuilt likewise, at --rate (default 1000 Hz).

The header ('#' lines, evaluation/trajectory.py) must name the robot and the path: without them
the file is refused (the plant, the path error and the controller's model all depend on them).
The robot, path, torque mode, friction and scheme come from the header exactly as `totp-bench
check` takes them (check_setup.resolve_setup), and the file's q columns are held to the path's IK
at its s (check_file.compare_q): a file whose q is not the path's motion is refused."""

from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ..errors import TotpError
from ..locations import file_kind as path_kind
from .reference import Reference, reference_from_samples, reference_from_table
from .settings import ExecutionError

DEFAULT_RATE = 1000.0
GRID_FILE = "trajectory.csv"


@dataclass
class Source:
    """A reference to execute and what it was made for."""
    reference: Reference
    robot: object
    path: object
    file: Path                # the file read
    folder: Path              # the default output folder (the run folder, or the file's folder)
    header: dict = field(default_factory=dict)
    setup: object = None      # check_setup.Setup (torque, friction, scheme as the header says)
    note: str = ""            # how the reference was made ("as written", "rebuilt from trajectory.csv at 2000 Hz")

    def describe(self) -> dict:
        h = self.header
        return {"file": str(self.file), "made_by": h.get("solver", ""), "status": h.get("status", ""),
                "robot": self.robot.name, "path": self.path.name, "torque": self.setup.torque,
                "friction": self.setup.friction, "scheme": self.setup.scheme, "certified": h.get("certified", ""),
                "reference": self.note}


def _rate_files(folder: Path) -> list:
    return sorted(p for p in folder.glob("trajectory_*hz.csv") if path_kind(p) != "missing")


def _same_rate(a: float, b: float) -> bool:
    return abs(a - b) <= 1e-9 * max(a, b)


def _file_rate(f) -> float:
    t = f.finite("t")
    return float(np.round(1.0 / np.median(np.diff(t)[:-1] if t.size > 2 else np.diff(t)), 6))


def find_trajectory(target, rate=None):
    """(file, rate to rebuild at or None): the file `execute` reads for `target` (a run folder or
    a file) at `rate` (None: the file's own); refusals are one TotpError naming the folder or file."""
    from ..evaluation.trajectory import controller_name
    target = Path(target)
    kind = path_kind(target)
    if kind == "missing":
        raise TotpError(f"{target}: no such run folder or trajectory file")
    if kind != "folder":
        return target, None
    files = _rate_files(target)
    grid = target / GRID_FILE
    has_grid = path_kind(grid) != "missing"
    if rate is None:
        if len(files) == 1:
            return files[0], None
        if len(files) > 1:
            raise TotpError(f"{target}: several controller-rate files ({', '.join(p.name for p in files)}): "
                            "give --rate to pick one")
        if has_grid:
            return grid, DEFAULT_RATE
    else:
        wanted = target / controller_name(rate)
        if path_kind(wanted) != "missing":
            return wanted, None
        if has_grid:
            return grid, float(rate)
        if files:
            raise TotpError(f"{target}: no trajectory at {rate:g} Hz ({', '.join(p.name for p in files)} only) and no "
                            f"{GRID_FILE} to rebuild one from: leave --rate out")
    raise TotpError(f"{target}: no trajectory file here (neither trajectory_<rate>hz.csv nor {GRID_FILE}): give a "
                    "folder written by `totp-bench run`, or a trajectory file")


def _needs_header(f):
    missing = [k for k in ("robot", "path") if not f.header.get(k)]
    if missing:
        raise f.error(f"no totp-bench header naming the {' and the '.join(missing)} (the '# robot: ...' and "
                      "'# path: ...' lines that `totp-bench run` writes): execute needs them to know the plant and "
                      "the path")


def load_source(target, rate=None) -> Source:
    """The Source of a run folder or trajectory file (module docstring)."""
    from ..evaluation.check_file import (_check_times, _profile, _samples, compare_q, file_kind, joint_columns,
                                         read_file)
    from ..evaluation.check_setup import resolve_setup
    from ..evaluation.checker import check_profile, snap_junctions
    target = Path(target)
    file, rebuild = find_trajectory(target, rate)
    f = read_file(file)
    kind = file_kind(f)
    _needs_header(f)
    folder = target if path_kind(target) == "folder" else file.parent
    if kind == "samples":
        t, s, sd, sdd = _samples(f)
        own = _file_rate(f)
        if rate is not None and not _same_rate(own, rate):
            raise f.error(f"sampled at {own:g} Hz, not at --rate {rate:g} Hz: a controller-rate file is executed as "
                          "written (give its run folder to rebuild the reference from its trajectory.csv at "
                          "another rate, or leave --rate out)")
        setup = resolve_setup(f, kind, sample_rate=1.0 / float(np.median(np.diff(t))))
    else:
        s, sd = _profile(f)
        if "t" in f.df.columns:
            _check_times(f, s, sd)
        rebuild = rebuild if rebuild is not None else (float(rate) if rate is not None else DEFAULT_RATE)
        setup = resolve_setup(f, kind, rate=rebuild)
    robot, path = setup.robot, setup.path
    qcols = joint_columns(f, robot)
    s_ik = np.clip(s, 0.0, 1.0) if kind == "samples" else snap_junctions(path, s)
    states = path.evaluate(s_ik)
    if qcols:
        compare_q(f, qcols, s, states[0], robot, path.name)
    try:
        if kind == "samples":
            ref = reference_from_table(f.df, robot.nq)
            note = f"{file.name} as written ({ref.rate:g} Hz)"
        else:
            rep = check_profile(robot, path, s, sd, setup.torque, setup.friction, rate=rebuild, scheme=setup.scheme,
                                keep_samples=True, grid_states=states)
            ref = reference_from_samples(rep.controller, rate=rebuild)
            note = f"rebuilt from {file.name} at {rebuild:g} Hz (the checker's samples of its grid profile)"
    except ExecutionError as exc:
        raise f.error(str(exc)) from None
    return Source(ref, robot, path, file, folder, dict(f.header), setup, note)
