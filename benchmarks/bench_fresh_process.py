"""A user's first run in a fresh process against the same run in a warm one (issue 19).

For every solver on the reference case (527 selective points, speed-dependent torque, full
friction; grid solvers at their default 2000 levels), and for reachability under certified
refinement in both schemes: one fresh Python process builds the problem (not timed), then calls
evaluation.run.run exactly as `totp-bench run` does (warm-up first, its wall time reported as
load_time), then runs the same solve WARM_RUNS more times in that process. The fresh-process
computation time is the first run's; the warm one the median of the others.

Target: fresh within 1.5x of warm, or within 5 ms of it, whichever is larger.

Run: python benchmarks/bench_fresh_process.py [SOLVER ...]   (all runs: writes results/fresh/fresh.md and fresh.csv;
every child a new interpreter, so numba's disk cache must hit for the target to hold: run it once
before, or it measures the first compilation too; with solver names, only their runs, printed)"""

import json
import statistics
import subprocess
import sys
import time

import pandas as pd

from _bench import REPO, write_results

WARM_RUNS = 2
CASES = [  # (label, solver, certify tolerance, scheme)
    *[(name, name, None, "collocation") for name in
      ("ni-like", "reachability", "toppra", "socp", "scp", "casadi", "nigm", "grid-dp", "iavrl-plus", "iavrl",
       "iql", "q-learning")],
    ("reachability, --certify 0.5", "reachability", 0.5, "collocation"),
    ("reachability, interpolation, --certify 0.5", "reachability", 0.5, "interpolation"),
    ("casadi, interpolation, --certify 0.5", "casadi", 0.5, "interpolation"),
]


def child(solver_name: str, certify, scheme: str) -> dict:
    """In the fresh process: the timed runs (what `run` reports), as a dict."""
    from totp_bench.evaluation.run import run
    from totp_bench.problem.scenario import Scenario, build
    from totp_bench.solvers import make_solver
    t0 = time.perf_counter()
    problem = build(Scenario(scheme=scheme))
    build_s = time.perf_counter() - t0
    times, load = [], None
    for i in range(1 + WARM_RUNS):
        t0 = time.perf_counter()
        res = run(problem, make_solver(solver_name), check=False, certify=certify, max_rounds=10)
        wall = time.perf_counter() - t0
        if i == 0:
            load, first_wall, status = res.row["load_time"], wall, res.solution.status
        times.append(res.solution.computation_time)
    return {"status": status, "fresh": times[0], "warm": statistics.median(times[1:]), "load_time": load,
            "first_wall": first_wall, "problem_build": build_s}


def fresh(solver_name, certify, scheme) -> dict:
    t0 = time.perf_counter()
    out = subprocess.run([sys.executable, __file__, "--child", solver_name, json.dumps(certify), scheme],
                         capture_output=True, text=True, cwd=REPO / "benchmarks")
    if out.returncode != 0:
        raise SystemExit(f"{solver_name}: the child failed:\n{out.stderr[-2000:]}")
    res = json.loads(out.stdout.strip().splitlines()[-1])
    res["process_wall"] = time.perf_counter() - t0
    return res


def main(out=None, only=None):
    """All CASES into `out`; with `only` (solver names), just those, printed and not written."""
    rows = []
    for label, name, certify, scheme in CASES:
        if only and name not in only:
            continue
        r = fresh(name, certify, scheme)
        allowed = max(1.5 * r["warm"], r["warm"] + 0.005)
        rows.append({"run": label, "status": r["status"], "fresh [s]": r["fresh"], "warm [s]": r["warm"],
                     "fresh / warm": r["fresh"] / r["warm"], "target met": r["fresh"] <= allowed,
                     "load_time [s]": r["load_time"], "process wall [s]": r["process_wall"]})
        print(f"{label:45s} fresh {r['fresh']:.4g} s  warm {r['warm']:.4g} s  load {r['load_time']:.3g} s",
              flush=True)
    df = pd.DataFrame(rows)
    if only:
        print(df.to_markdown(index=False, floatfmt=".4g"))
        return
    met = int(df["target met"].sum())
    body = ("Each row: a new Python process builds the reference problem (527 selective points, speed-dependent "
            "torque, full friction; grid solvers 2000 levels), then `evaluation.run.run` as `totp-bench run` "
            f"calls it (warm-up first: load_time), then {WARM_RUNS} more runs in the same process (warm: their "
            "median). Computation time = the solver's build + solve (certify: the whole refinement loop). "
            "Target: fresh within 1.5x of warm or within 5 ms, whichever is larger.\n\n"
            f"**{met} of {len(df)} runs meet the target.**\n\n" + df.to_markdown(index=False, floatfmt=".4g"))
    write_results("fresh", "Fresh process against warm", body, frame=df, out=out)

if __name__ == "__main__":
    if len(sys.argv) > 1 and sys.argv[1] == "--child":
        print(json.dumps(child(sys.argv[2], json.loads(sys.argv[3]), sys.argv[4])))
    else:
        main(only=sys.argv[1:])
