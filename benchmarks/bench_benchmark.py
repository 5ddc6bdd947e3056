"""The committed benchmark run and its speed (docs/benchmark.md).

Part `reference`: `totp-bench benchmark SET --jobs 2 --out results/benchmark/SET` for each shipped
set, every solver the set is meant for at default settings (the learners are meant for `paper`
and `grid` only), each a fresh process, its wall clock timed.
Part `speed`: `paper`, `arms` and `hard` with the non-learner solvers (`--solvers non-learners`),
each a fresh process into a new temporary folder (nothing resumed), timed: the issue's target is
15 minutes for the three on this 2-core machine. Writes results/benchmark/speed.md and .csv.

    python benchmarks/bench_benchmark.py [--parts reference,speed] [--sets paper,arms,...] [--jobs 2]
"""

import argparse
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import pandas as pd

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _bench import REPO, write_results  # noqa: E402

SETS = ("paper", "arms", "hard", "scale", "grid")
SPEED_SETS = ("paper", "arms", "hard")
TARGET_MIN = 15.0


def run(argv) -> float:
    """Wall clock [s] of one fresh `totp-bench` process; its failure ends the benchmark."""
    t0 = time.perf_counter()
    proc = subprocess.run([sys.executable, "-m", "totp_bench.cli", *argv], cwd=REPO)
    if proc.returncode != 0:
        raise SystemExit(f"totp-bench {' '.join(argv)}: exit {proc.returncode}")
    return time.perf_counter() - t0


def reference(sets, jobs):
    for name in sets:
        secs = run(["benchmark", name, "--jobs", str(jobs), "--quiet", "--out", f"results/benchmark/{name}"])
        print(f"{name}: {secs:.0f} s", flush=True)


def speed(sets, jobs):
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        for name in sets:
            out = Path(tmp) / name
            secs = run(["benchmark", name, "--solvers", "non-learners", "--jobs", str(jobs), "--quiet",
                        "--out", str(out)])
            res = pd.read_csv(out / "results.csv")
            rows.append({"set": name, "runs": len(res), "failed": int((res["status"] == "failed").sum()),
                         "wall_s": round(secs, 1), "solve_s_sum": round(float(res["computation_time"].sum()), 1)})
            print(rows[-1], flush=True)
    frame = pd.DataFrame(rows)
    total = frame["wall_s"].sum() / 60
    verdict = "within" if total <= TARGET_MIN else "over"
    body = (f"`totp-bench benchmark SET --solvers non-learners --jobs {jobs}`, one fresh process per set, a new "
            f"folder each (nothing resumed), on this 2-core machine: **{total:.1f} min** for "
            f"{', '.join(sets)} together, {verdict} the target of {TARGET_MIN:g} min. `solve_s_sum` is the sum of "
            "the runs' computation times (build + solve), the rest is the check, the problems' IK and the "
            "process start.\n\n" + frame.to_markdown(index=False))
    write_results("benchmark", "Benchmark speed: the paper, arms and hard sets, non-learners", body, frame,
                  name_as="speed")


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--parts", default="reference,speed")
    ap.add_argument("--sets", default=None, help="comma-separated sets (default: all for reference, "
                                                 "paper,arms,hard for speed)")
    ap.add_argument("--jobs", type=int, default=2)
    args = ap.parse_args()
    parts = [p.strip() for p in args.parts.split(",") if p.strip()]
    chosen = [s.strip() for s in args.sets.split(",")] if args.sets else None
    if "reference" in parts:
        reference(chosen or SETS, args.jobs)
    if "speed" in parts:
        speed(chosen or SPEED_SETS, args.jobs)


if __name__ == "__main__":
    main()
