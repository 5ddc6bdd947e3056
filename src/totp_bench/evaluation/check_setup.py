"""What `totp-bench check` checks a file against: robot, path, torque mode, friction, scheme, rate
and tolerance, each from the option when given, else from the file's header, else the default.

The header (trajectory.py) says what the file was made for. An option that contradicts it on the
robot, path, torque, friction or scheme is refused (one line, exit 2): a trajectory checked on
another robot, path or set of limits than it was made for is another question, and the verdict
would not be about the file. The rate and the tolerance may differ (a re-check at 5 kHz, a
stricter tolerance). Without a header (older files, other tools), the defaults are those of
`run` and the verdict says what it assumed. The tolerance defaults to the header's (the run's
--certify, else the run's verdict tolerance), else EXECUTABLE_TOL_PCT: `check` agrees with the
verdict of the run that wrote the file."""

from dataclasses import dataclass, field
from pathlib import Path

from ..errors import TotpError
from ..model.path_file import load_path
from ..model.robot import FRICTION_MODES, TORQUE_MODES
from ..model.robot_file import load_robot
from ..problem.scheme import SCHEMES
from ..problem.scenario import Scenario, load_scenario_path
from .checker import EXECUTABLE_TOL_PCT

DEFAULT_RATE = 1000.0
MIN_RATE, MAX_RATE = 1.0, 1e6   # Hz: a controller rate (the check's, an export's; 1 MHz is a 1 us period)


def rate_problem(rate, what: str = "--rate") -> str:
    """What is wrong with a controller rate, as text naming `what`; "" if it is one."""
    import math
    import numbers
    if isinstance(rate, bool) or not isinstance(rate, numbers.Real) or not (math.isfinite(rate) and
                                                                           MIN_RATE <= rate <= MAX_RATE):
        shown = f"{rate:g}" if isinstance(rate, numbers.Real) and not isinstance(rate, bool) else repr(rate)
        return f"{what} {shown}: must be a controller rate in [{MIN_RATE:g}, {MAX_RATE:g}] Hz"
    return ""
RATE_RTOL = 1e-6    # a controller-rate file's t spacing against its header's rate_hz
OPTION = {"robot": "--robot", "path": "--path", "torque": "--torque", "friction": "--friction", "scheme": "--scheme"}
ALLOWED = {"torque": TORQUE_MODES, "friction": FRICTION_MODES, "scheme": SCHEMES}
SOURCE = {"header": "the file's", "option": "given", "default": "default"}


@dataclass
class Setup:
    robot: object
    path: object
    torque: str
    friction: str
    scheme: str
    rate: float | None         # None for a controller-rate file (its samples are checked as given)
    tolerance: float
    header: dict
    source: dict = field(default_factory=dict)   # field -> "header", "option" or "default"

    def describe(self) -> str:
        """One line: what made the file (its header) or what is assumed, and the tolerance used."""
        h = self.header
        tol = f"tolerance {self.tolerance:g} % ({SOURCE[self.source['tolerance']]})"
        rate = f" at {self.rate:g} Hz ({SOURCE[self.source['rate']]})," if self.rate is not None else ""
        if h:
            made = (f"made by {h.get('solver', '?')} ({h.get('status', '?')}) on {self.robot.name} / {self.path.name}, "
                    f"torque {self.torque}, friction {self.friction}, scheme {self.scheme}, {h.get('points', '?')} "
                    f"points ({h.get('discretisation', '?')}), certified: {h.get('certified', '?')}")
            return f"header: {made}; checked{rate} {tol}"
        return (f"no header (an older file, or another tool's): robot {self.robot.name}, path {self.path.name}, "
                f"torque {self.torque}, friction {self.friction}, scheme {self.scheme}; checked{rate} {tol}")

    def assumed(self) -> str:
        """What the verdict rests on without a header: the defaults it took, e.g.
        ' [no header: assumed robot gsk_rb03a1, path ...]'; '' with a header or all given."""
        if self.header:
            return ""
        names = {"robot": self.robot.name, "path": self.path.name, "torque": self.torque,
                 "friction": self.friction, "scheme": self.scheme}
        took = [f"{k} {v}" for k, v in names.items() if self.source.get(k) == "default"]
        return f" [no header: assumed {', '.join(took)}]" if took else ""


def _choice(f, key, given, default):
    hv = f.header.get(key)
    if hv is not None and hv not in ALLOWED[key]:
        raise f.error(f"header: {key} {hv!r}: expected one of {', '.join(ALLOWED[key])}")
    if given is not None and hv is not None and given != hv:
        raise f.error(f"made for {key} {hv} (its header), not {given} ({OPTION[key]}): leave {OPTION[key]} out")
    if given is not None:
        return given, "option"
    return (hv, "header") if hv is not None else (default, "default")


def _robot(f, given):
    name = f.header.get("robot")
    if given is not None:
        rb = load_robot(given)
        if name is not None and rb.name != name:
            raise f.error(f"made for robot {name} (its header), not {rb.name} (--robot): leave --robot out")
        return rb, "option"
    if name is None:
        return load_robot(Scenario.robot), "default"
    folder = f.header.get("robot_folder")
    try:
        rb = load_robot(folder if folder and Path(folder).is_dir() else name)
    except TotpError as exc:
        raise f.error(f"header: robot {name}: {exc} (give --robot)") from None
    if rb.name != name:
        raise f.error(f"header: robot {name}, but {folder or name} holds robot {rb.name} (give --robot)")
    return rb, "header"


def _path(f, rb, given):
    name = f.header.get("path")
    if given is not None:
        jp = load_path(given, rb)
        if name is not None and jp.name != name:
            raise f.error(f"made for path {name} (its header), not {jp.name} (--path): leave --path out")
        return jp, "option"
    if name is None:
        return load_scenario_path(rb, None), "default"
    pf = f.header.get("path_file")
    try:   # the file it was made with, else a path of that file's name on the search path
        jp = load_path(pf if pf and Path(pf).is_file() else Path(pf or name).stem, rb)
    except TotpError as exc:
        raise f.error(f"header: path {name}: {exc} (give --path)") from None
    if jp.name != name:
        raise f.error(f"header: path {name}, but {pf or name} is path {jp.name} (give --path)")
    return jp, "header"


def _number(f, key, given, default):
    if given is not None:
        return float(given), "option"
    hv = f.header.get(key)
    if hv is None:
        return default, "default"
    try:
        v = float(hv)
    except ValueError:
        raise f.error(f"header: {key} {hv!r} is not a number") from None
    if not (v == v and v >= 0 and v != float("inf")):
        raise f.error(f"header: {key} {hv!r} must be a finite number >= 0")
    return v, "header"


def resolve_setup(f, kind, robot=None, path=None, torque=None, friction=None, rate=None, scheme=None,
                  tolerance=None, sample_rate=None) -> Setup:
    """The Setup of file f (check_file.TrajectoryFile) of kind "grid" or "samples"; the options
    as given (None: not given); sample_rate, the t spacing of a controller-rate file."""
    src = {}
    vals = {}
    for key, given, default in (("torque", torque, Scenario.torque), ("friction", friction, Scenario.friction),
                                ("scheme", scheme, Scenario.scheme)):
        vals[key], src[key] = _choice(f, key, given, default)
    rate_v, src["rate"] = _number(f, "rate_hz", rate, DEFAULT_RATE)
    if kind == "samples":
        if src["rate"] == "header" and abs(sample_rate / rate_v - 1) > RATE_RTOL:
            raise f.error(f"header: rate_hz {rate_v:g}, but t is spaced at {sample_rate:.6g} Hz")
        rate_v = None
    elif rate_v <= 0:
        raise f.error(f"header: rate_hz {rate_v:g} must be positive")
    tol, src["tolerance"] = _number(f, "tolerance_pct", tolerance, EXECUTABLE_TOL_PCT)
    rb, src["robot"] = _robot(f, robot)
    jp, src["path"] = _path(f, rb, path)
    return Setup(rb, jp, vals["torque"], vals["friction"], vals["scheme"], rate_v, tol, dict(f.header), src)
