"""Where the toolkit finds its data and puts its results.

Data (robots, paths, solver settings) is searched, in order, in each folder of the environment
variable TOTP_BENCH_HOME (several folders separated by os.pathsep, as in PATH), then in the
package's own data (`totp_bench/data`, read through importlib.resources). A folder of the search
path may hold any of:

    robots/NAME/robot.toml    a robot (`--robot NAME`)
    paths/NAME.toml           a path (`--path NAME`)
    solvers/NAME.toml         settings of solver NAME over its defaults ([settings] table)

The first hit wins, so a user's robot or settings file shadows a shipped one of the same name.
Results go to `--out`, by default ./totp-bench-results/ in the current directory."""

import atexit
import contextlib
import importlib.resources
import os
from pathlib import Path

KINDS = ("robots", "paths", "solvers")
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
    """The folders of TOTP_BENCH_HOME, in order (empty when it is not set)."""
    env = os.environ.get("TOTP_BENCH_HOME", "")
    return [Path(p).expanduser() for p in env.split(os.pathsep) if p.strip()]


def search_dirs(kind: str) -> list[Path]:
    """Where data of one kind ("robots", "paths", "solvers") is looked for, first hit first."""
    if kind not in KINDS:
        raise ValueError(f"unknown data kind {kind!r}")
    return [h / kind for h in home_dirs()] + [package_data() / kind]


def describe(kind: str) -> str:
    """The search path of one kind, as text for error messages."""
    return ", ".join(str(d) for d in search_dirs(kind))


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
    """The first robot folder (kind "robots") or file NAME.toml ("paths", "solvers") of that name
    on the search path, or None."""
    if not name or "/" in name or "\\" in name or name in (".", ".."):
        return None
    for d in search_dirs(kind):
        cand = d / name if kind == "robots" else d / (name if name.endswith(".toml") else f"{name}.toml")
        if is_file(cand / "robot.toml" if kind == "robots" else cand):
            return cand
    return None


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
