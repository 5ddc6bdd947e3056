"""The README's two quick-start commands as CI runs them, timed: a fresh clone of HEAD (so a cold
numba cache: no compiled kernel is in a fresh clone), `bash .ci/run` with CI=true, its output
parsed for the quick-start run's learning and loading times and pytest's count and time.

Run: python benchmarks/bench_suite.py   (commit first: it clones HEAD; writes
results/suite/suite.json and ci_output.txt, the tail of the run's output)"""

import json
import os
import re
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from _bench import REPO, commit


def parse(out: str) -> dict:
    """The figures of .ci/run's output: its step marks, the quick-start run's summary, pytest's line."""
    marks = {m.group(1): float(m.group(2)) for m in re.finditer(r"^ci-step (\S+) (\d+(?:\.\d+)?)$", out, re.M)}
    comp = re.search(r"computation time\s+([\d.]+) s", out)
    load = re.search(r"loading compiled code before it ([\d.]+) s", out)
    tests = re.search(r"^=+ (\d+) passed(?:, (\d+) skipped)?.* in ([\d.]+)s", out, re.M)
    if not (comp and tests and {"quickstart-start", "quickstart-end", "pytest-start", "pytest-end"} <= set(marks)):
        raise SystemExit("the output of .ci/run lacks the figures this script reads:\n" + out[-3000:])
    return {"learning_s": float(comp.group(1)), "load_s": float(load.group(1)) if load else 0.0,
            "quickstart_wall_s": marks["quickstart-end"] - marks["quickstart-start"],
            "tests": int(tests.group(1)), "skipped": int(tests.group(2) or 0),
            "pytest_reported_s": float(tests.group(3)), "pytest_s": marks["pytest-end"] - marks["pytest-start"],
            "install_s": marks["quickstart-start"] - marks.get("install-start", marks["quickstart-start"])}


def main(out=REPO / "results" / "suite"):
    head = commit()
    with tempfile.TemporaryDirectory() as tmp:
        clone = Path(tmp) / "clone"
        subprocess.run(["git", "clone", "--quiet", str(REPO), str(clone)], check=True)
        env = {k: v for k, v in os.environ.items() if k != "VIRTUAL_ENV"} | {"CI": "true", "TMPDIR": tmp}
        t0 = time.time()
        res = subprocess.run(["bash", ".ci/run"], cwd=clone, env=env, capture_output=True, text=True,
                             stdin=subprocess.DEVNULL)
        wall = time.time() - t0
    text = res.stdout + res.stderr
    out.mkdir(parents=True, exist_ok=True)
    (out / "ci_output.txt").write_text(text[-20000:])
    if res.returncode != 0:
        sys.exit(f".ci/run failed (exit {res.returncode}); its output: {out / 'ci_output.txt'}")
    figures = {"commit": head, "ci_wall_s": wall, **parse(text)}
    (out / "suite.json").write_text(json.dumps(figures, indent=1) + "\n")
    print(json.dumps(figures, indent=1))


if __name__ == "__main__":
    main()
