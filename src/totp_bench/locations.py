"""Where the toolkit finds its data and puts its results.

Data (robots, paths, solver settings) is searched, in order, in each folder of the environment
variable TOTP_BENCH_HOME (several folders separated by os.pathsep, as in PATH), then in the
package's own data (`totp_bench/data`, read through importlib.resources). A folder of the search
path may hold any of:

    robots/NAME/robot.toml    a robot (`--robot NAME`)
    paths/NAME.toml           a path (`--path NAME`)
    solvers/NAME.toml         settings of solver NAME over its defaults ([settings] table)
    model-sets/NAME.toml      a model set: plants a plan is checked or run on (model/plant_file.py)
    test-sets/NAME.toml       a benchmark test set (`totp-bench benchmark NAME`; experiments/testset.py)

The first hit wins, so a user's robot or settings file shadows a shipped one of the same name.
Every folder of TOTP_BENCH_HOME must exist (a missing one or a file there is a TotpError naming
it: a typo must not hide the user's data), and every file read by name must be a regular file
(open_regular: a FIFO or a device is refused, never read, so nothing blocks on it).
Results go to `--out`, by default ./totp-bench-results/ in the current directory."""

import atexit
import contextlib
import importlib.resources
import os
import stat
from pathlib import Path

from .errors import TotpError

KINDS = ("robots", "paths", "solvers", "model-sets", "test-sets")
RESULTS = "totp-bench-results"   # the default results folder, in the current directory
_PACKAGE_DATA: Path | None = None


def package_data() -> Path:
    """The package's data folder as a file-system path (pinocchio reads URDFs by path). For an
    installation that is not a folder (a zip), importlib.resources extracts it once per process."""
    global _PACKAGE_DATA
    if _PACKAGE_DATA is None:
        res = importlib.resources.files("totp_bench") / "data"
        if isinstance(res, Path):
            _PACKAGE_DATA = res
        else:  # pragma: no cover - zip imports only
            stack = contextlib.ExitStack()
            atexit.register(stack.close)
            _PACKAGE_DATA = Path(stack.enter_context(importlib.resources.as_file(res)))
    return _PACKAGE_DATA


def home_dirs() -> list[Path]:
    """The folders of TOTP_BENCH_HOME, in order (empty when it is not set); one that is not an
    existing folder is a TotpError naming it."""
    env = os.environ.get("TOTP_BENCH_HOME", "")
    dirs = [Path(p).expanduser() for p in env.split(os.pathsep) if p.strip()]
    for d in dirs:
        kind = file_kind(d)
        if kind != "folder":
            what = "does not exist" if kind == "missing" else f"is {kind}, not a folder"
            raise TotpError(f"TOTP_BENCH_HOME: {d} {what} (each of its folders, separated by {os.pathsep!r}, "
                            "must be a folder holding robots/, paths/, solvers/, model-sets/ or test-sets/)")
    return dirs


def search_dirs(kind: str) -> list[Path]:
    """Where data of one kind (KINDS) is looked for, first hit first."""
    if kind not in KINDS:
        raise ValueError(f"unknown data kind {kind!r}")
    return [h / kind for h in home_dirs()] + [package_data() / kind]


def describe(kind: str) -> str:
    """The search path of one kind, as text for error messages."""
    return ", ".join(str(d) for d in search_dirs(kind))


def file_kind(path) -> str:
    """What is at `path` (following links): "a regular file", "folder", "missing", or the kind of
    the special file ("a FIFO (named pipe)", "a socket", "a device"); "missing" too for a name
    the file system cannot look up (NUL, too long)."""
    try:
        mode = os.stat(path).st_mode
    except (OSError, ValueError):
        return "missing"
    if stat.S_ISREG(mode):
        return "a regular file"
    if stat.S_ISDIR(mode):
        return "folder"
    if stat.S_ISFIFO(mode):
        return "a FIFO (named pipe)"
    if stat.S_ISSOCK(mode):
        return "a socket"
    return "a device" if stat.S_ISCHR(mode) or stat.S_ISBLK(mode) else "a special file"


def not_regular(path, what="file") -> str:
    """Why `path` cannot be read as a `what` (a regular file), as text naming it; "" if it can."""
    kind = file_kind(path)
    if kind == "a regular file":
        return ""
    if kind == "missing":
        return f"{path}: file not found"
    if kind == "folder":
        return f"{path}: a folder, not a {what}"
    return f"{path}: {kind}, not a regular file"


def open_regular(path, error=TotpError, what="file"):
    """`path` opened for binary reading if it is a regular file, else `error` naming it (not_regular).
    The file is opened non-blocking and checked again on the open descriptor, so a FIFO put there
    meanwhile is refused too, never waited on."""
    bad = not_regular(path, what)
    if bad:
        raise error(bad)
    try:
        fd = os.open(path, os.O_RDONLY | os.O_NONBLOCK | getattr(os, "O_CLOEXEC", 0))
    except OSError as exc:
        raise error(f"{path}: cannot be read ({exc.strerror or exc})") from None
    if not stat.S_ISREG(os.fstat(fd).st_mode):
        os.close(fd)
        raise error(not_regular(path, what) or f"{path}: not a regular file")
    os.set_blocking(fd, True)
    return os.fdopen(fd, "rb")


def is_file(path) -> bool:
    """Path(path).is_file(), False for a name the file system cannot look up (NUL, too long)."""
    try:
        return Path(path).is_file()
    except (OSError, ValueError):
        return False


def is_dir(path) -> bool:
    """Path(path).is_dir(), False for a name the file system cannot look up."""
    try:
        return Path(path).is_dir()
    except (OSError, ValueError):
        return False


def find(kind: str, name: str) -> Path | None:
    """The first robot folder (kind "robots") or file NAME.toml (the other kinds) of that name
    on the search path, or None. A hit that is not a regular file (a folder NAME.toml, a FIFO
    robot.toml) is a TotpError naming it, not a miss: it would shadow the next folder's file."""
    if not name or "/" in name or "\\" in name or name in (".", ".."):
        return None
    for d in search_dirs(kind):
        cand = d / name if kind == "robots" else d / (name if name.endswith(".toml") else f"{name}.toml")
        target = cand / "robot.toml" if kind == "robots" else cand
        if is_file(target):
            return cand
        if file_kind(target) != "missing":
            raise TotpError(not_regular(target, {"robots": "robot file", "paths": "path file",
                                                 "solvers": "settings file", "model-sets": "model-set file",
                                                 "test-sets": "test-set file"}[kind]))
    return None


_LABELS = {"paths": ("path", "paths", "path file"), "test-sets": ("test set", "sets", "test-set file")}


def find_data_file(kind: str, given, error) -> Path:
    """A data file of `kind` ("paths" or "test-sets"): an existing file as given, else NAME (with or
    without .toml) on the search path; else `error` (a TotpError subclass) naming what was looked
    for and where (a path-like name: "file not found"; a bare name: the search path and its names)."""
    one, many, what = _LABELS[kind]
    p = Path(str(given))
    if is_file(p):
        return p
    if file_kind(p) not in ("missing", "a regular file"):
        raise error(not_regular(p, what))
    found = find(kind, str(given))
    if found is not None:
        return found
    if p.suffix == ".toml" or len(p.parts) > 1:
        raise error(f"{p}: file not found")
    raise error(f"{one} {str(given)!r} not found: not a file, and not one of the {many} in "
                f"{describe(kind)} ({', '.join(names(kind)) or 'none'})")


def names(kind: str) -> list[str]:
    """Every name of one kind on the search path (each once, sorted)."""
    out = set()
    for d in search_dirs(kind):
        if not d.is_dir():
            continue
        for p in d.iterdir():
            if kind == "robots" and (p / "robot.toml").is_file():
                out.add(p.name)
            elif kind != "robots" and p.suffix == ".toml" and p.is_file():
                out.add(p.stem)
    return sorted(out)


def default_results() -> Path:
    """./totp-bench-results in the current directory (the default of --out)."""
    return Path.cwd() / RESULTS
