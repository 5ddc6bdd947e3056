"""What the benchmark scripts share: the repository they live in, the commit of its code, and the one
writer of their committed results (results/NAME/NAME.md and .csv, each naming the commit)."""

import os
import resource
import subprocess
import sys
import time
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]


def _git(*args) -> str:
    out = subprocess.run(["git", "-C", str(REPO), *args], capture_output=True, text=True, timeout=10)
    return out.stdout.strip() if out.returncode == 0 else ""


def commit() -> str:
    """The short hash of the repository's HEAD (every result says which code made it), or "unknown"."""
    try:
        return _git("rev-parse", "--short", "HEAD") or "unknown"
    except (OSError, subprocess.SubprocessError):
        return "unknown"


def code_commit() -> str:
    """commit(), with "+dirty" when the package's code or benchmarks/ differ from it (uncommitted or
    untracked files): then the figures were not made by the commit named (provenance.commit)."""
    from totp_bench.provenance import commit as package_commit
    return package_commit(REPO / "benchmarks") or commit()


def source_line(script: str, argv=None, stamp=None) -> str:
    """One line saying what made a result: the command (SCRIPT and `argv`, else this process's
    arguments), the commit (`stamp`, else code_commit()), the CPU, the date and the versions."""
    from totp_bench.provenance import provenance
    prov = provenance()
    args = " ".join(sys.argv[1:] if argv is None else argv)
    cmd = f"python benchmarks/{script}" + (f" {args}" if args else "")
    return (f"Made by `{cmd}` at commit {stamp or code_commit()}; {prov['cpu']}, {prov['date_utc']}; versions "
            + ", ".join(f"{k} {v}" for k, v in prov["versions"].items()) + ".")


def write_results(name: str, title: str, body: str, frame=None, script: str | None = None, out=None,
                  name_as: str | None = None) -> Path:
    """Write results/NAME/NAME.md: "# TITLE (benchmarks/SCRIPT, commit C)", the source line, then
    BODY (markdown); with `frame` (a pandas DataFrame), also NAME.csv, each row with a commit
    column. `out` replaces the folder results/NAME (a trial run); `name_as` names the files in the
    folder otherwise (results/readings/prior.md). Prints the markdown; returns the folder."""
    from totp_bench.atomic import write_frame, write_text
    script = script or Path(sys.argv[0]).name
    folder = Path(out) if out is not None else REPO / "results" / name
    name = name_as or name
    stamp = code_commit()
    text = f"# {title} (benchmarks/{script}, commit {stamp})\n\n{source_line(script, stamp=stamp)}\n\n{body.strip()}\n"
    if frame is not None:
        frame = frame.assign(commit=stamp)
        write_frame(folder / f"{name}.csv", frame)
        text += f"\nThe rows as CSV: [{name}.csv]({name}.csv).\n"
    write_text(folder / f"{name}.md", text)
    print(text)
    return folder


# --- memory and timing of a benchmark's child processes and calls -----------------------------------
def rss_mb() -> float:
    """This process's resident set now [MB] (/proc/self/statm)."""
    with open("/proc/self/statm") as fh:
        return int(fh.read().split()[1]) * os.sysconf("SC_PAGE_SIZE") / 2**20


def peak_mb() -> float:
    """This process's peak resident set since its start (or a reset of /proc/self/clear_refs) [MB]."""
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0     # kB on Linux


def watch_memory(proc, max_mb: float, state: dict):
    """Kill proc when its resident set passes max_mb (state["killed"] = the MB seen); run it in a
    thread beside proc.communicate()."""
    path = f"/proc/{proc.pid}/status"
    while proc.poll() is None:
        try:
            with open(path) as fh:
                kb = next(int(line.split()[1]) for line in fh if line.startswith("VmRSS:"))
        except (OSError, StopIteration, ValueError):
            return
        if kb / 1024.0 > max_mb:
            state["killed"] = kb / 1024.0
            proc.kill()
            return
        time.sleep(0.1)


def time_calls(module, name: str, spent: dict, label: str | None = None):
    """Replace module.name by a wrapper adding its wall time to spent[label] (label: name)."""
    real, label = getattr(module, name), label or name

    def timed(*a, **k):
        t0 = time.perf_counter()
        try:
            return real(*a, **k)
        finally:
            spent[label] = spent.get(label, 0.0) + time.perf_counter() - t0
    setattr(module, name, timed)
