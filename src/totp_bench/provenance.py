"""What a result was made with: toolkit and dependency versions, the git commit of the code, Python,
CPU, date (UTC)."""

import datetime as _dt
import functools
import platform
import subprocess
from pathlib import Path
from importlib.metadata import PackageNotFoundError, version

from . import __version__

PACKAGES = ("pin", "toppra", "cvxpy", "clarabel", "casadi", "numba", "numpy", "scipy", "pandas")


def cpu_name() -> str:
    try:
        with open("/proc/cpuinfo") as fh:
            for line in fh:
                if line.startswith("model name"):
                    return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or platform.machine()


def versions() -> dict:
    out = {"totp-bench": __version__, "python": platform.python_version()}
    for p in PACKAGES:
        try:
            out[p] = version(p)
        except PackageNotFoundError:
            out[p] = "absent"
    return out


def _is_this_project(top: Path) -> bool:
    """Whether the git work tree at `top` is totp-bench's own (its pyproject names it)."""
    try:
        return 'name = "totp-bench"' in (top / "pyproject.toml").read_text(encoding="utf-8")
    except OSError:
        return False


@functools.cache
def commit(*also) -> str:
    """The short git commit of the package's code, "+dirty" when its source (or the paths `also`:
    the benchmarks, say) differs from it; "" when the package is not in a git checkout of this
    project (an installed wheel)."""
    src = Path(__file__).resolve().parent
    try:
        top = subprocess.run(["git", "-C", str(src), "rev-parse", "--show-toplevel"], capture_output=True, text=True,
                             timeout=10)
        if top.returncode != 0 or not _is_this_project(Path(top.stdout.strip())):
            return ""   # not a checkout, or the package installed inside another project's repository
        head = subprocess.run(["git", "-C", str(src), "rev-parse", "--short", "HEAD"], capture_output=True, text=True,
                              timeout=10)
        if head.returncode != 0:
            return ""
        dirty = subprocess.run(["git", "-C", str(src), "status", "--porcelain", "--", ".", *map(str, also)],
                               capture_output=True, text=True, timeout=10).stdout.strip()
        return head.stdout.strip() + ("+dirty" if dirty else "")
    except (OSError, subprocess.SubprocessError):
        return ""


def provenance() -> dict:
    return {"date_utc": _dt.datetime.now(_dt.timezone.utc).strftime("%Y-%m-%dT%H:%M:%SZ"),
            "cpu": cpu_name(), "platform": platform.platform(), "commit": commit(), "versions": versions()}
