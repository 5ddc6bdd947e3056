"""socp's memory and time against N (issue 23, item 2): peak resident memory above the baseline,
build (the conic program's assembly), solve and T, per N, on the reference case (gsk_rb03a1 on its
default path, speed-dependent torque, full friction, collocation) at N uniform points (the
selective discretisation of this path stops near 4,000 points), each N in a fresh process so that
the peaks do not mix:

- the child loads the package and warms the solver up on a small problem (evaluation/run.warm_up,
  as every run does), then builds the problem and its MVC: the problem's own footprint is the
  resident set after that above the one before (and its build's peak, ru_maxrss, apart; the rows
  are built by the solve);
- it then resets the peak (/proc/self/clear_refs, 5: the high-water mark and ru_maxrss) and runs
  the timed solve (evaluation/run.run, check off): the solver's peak is ru_maxrss after the solve
  above the resident set before it, all of it C allocations included (Clarabel, scipy, numpy);
- build time is the Solution's build_time (the rows and the assembly of the conic data, counted
  in the computation time; every timed solve rebuilds the rows and the MVC), solve time its
  solve_time (the MVC, the tangent bound, Clarabel, the exact-row check).

    python benchmarks/bench_socp_memory.py [--points 527,2000,10000,50000] [--solvers socp,scp]
        [--scheme collocation] [--discretisation uniform] [--out DIR]

Writes results/socp_memory/socp_memory.md and .csv (naming the commit), or DIR with --out. A child
above --max-gb of resident memory (watched every 0.1 s) or past --timeout is stopped and its row
says so. Timings are one solve on a possibly shared machine: indicative; the memory figures are not
affected by the load."""

import argparse
import json
import subprocess
import sys
import threading
import time
from pathlib import Path

import pandas as pd

from totp_bench.reports.markdown import markdown_table
from _bench import peak_mb, rss_mb, watch_memory, write_results

POINTS = (527, 2000, 10000, 50000)
MEMORY_TARGET_MB = 300.0          # issue 23: at most 300 MB above the baseline at N = 10,000


# --- the child: one (solver, N) in this fresh process ----------------------------------------------
def reset_peak() -> bool:
    """Reset the peak resident set (ru_maxrss and VmHWM) to the current one: Linux >= 4.0."""
    try:
        with open("/proc/self/clear_refs", "w") as fh:
            fh.write("5")
        return True
    except OSError:
        return False


def child(solver: str, n: int, scheme: str, discretisation: str) -> dict:
    from totp_bench.evaluation.run import run, warm_up
    from totp_bench.problem.scenario import Scenario, build
    from totp_bench.solvers import make_solver
    sv = make_solver(solver)
    warm_up(sv, build(Scenario(points=100, scheme=scheme)))   # the libraries loaded: not this N's cost
    if not reset_peak():
        raise SystemExit("cannot reset the peak resident set (/proc/self/clear_refs): no per-solve peak")
    start = rss_mb()
    t0 = time.perf_counter()
    problem = build(Scenario(points=n, scheme=scheme, discretisation=discretisation))
    problem.mvc
    problem_s = time.perf_counter() - t0
    problem_peak = peak_mb()
    reset_peak()
    base = rss_mb()
    res = run(problem, sv, check=False)
    peak = peak_mb()
    sol = res.solution
    ex = sol.extras
    return {"solver": solver, "points": problem.N, "scheme": scheme, "discretisation": discretisation,
            "status": sol.status,
            "reason": sol.reason or "", "T [s]": res.row["execution_time"],
            "build [s]": sol.build_time, "solve [s]": sol.solve_time, "computation [s]": sol.computation_time,
            "build / solve": sol.build_time / sol.solve_time if sol.solve_time > 0 else float("nan"),
            "peak above baseline [MB]": max(peak - base, 0.0),
            "clarabel": ex.get("clarabel_status", ",".join(ex.get("clarabel_statuses", []))),
            "iterations": ex.get("clarabel_iterations", ex.get("subproblems", "")),
            "problem build [s]": problem_s, "problem [MB]": base - start,
            "problem build peak [MB]": max(problem_peak - start, 0.0), "baseline [MB]": base}


# --- the parent ---------------------------------------------------------------------------------------
def one(solver: str, n: int, scheme: str, discretisation: str, timeout: float, max_mb: float) -> dict:
    """The child's row, or a row saying why it stopped."""
    proc = subprocess.Popen([sys.executable, __file__, "--child", solver, str(n), scheme, discretisation],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    state = {}
    threading.Thread(target=watch_memory, args=(proc, max_mb, state), daemon=True).start()
    stopped = {"solver": solver, "points": n, "scheme": scheme, "status": "stopped"}
    try:
        out, err = proc.communicate(timeout=timeout)
    except subprocess.TimeoutExpired:
        proc.kill()
        proc.communicate()
        return {**stopped, "reason": f"over the {timeout:g} s time limit"}
    if "killed" in state:
        return {**stopped, "reason": f"over the memory cap ({state['killed']:.0f} MB resident > {max_mb:.0f} MB)"}
    if proc.returncode != 0:
        last = " ".join(err.strip().splitlines()[-1:]) or f"exit {proc.returncode}"
        return {**stopped, "reason": f"crashed: {last}"}
    return json.loads(out.strip().splitlines()[-1])


# (column, format of its numbers) of the markdown table; the csv has every field at full precision
COLUMNS = (("solver", ""), ("points", ""), ("status", ""), ("T [s]", ".9f"), ("peak above baseline [MB]", ".0f"),
           ("build [s]", ".3f"), ("solve [s]", ".3f"), ("build / solve", ".2f"), ("clarabel", ""),
           ("iterations", ""), ("problem [MB]", ".0f"), ("problem build peak [MB]", ".0f"),
           ("problem build [s]", ".2f"), ("reason", ""))


def cell(value, spec: str):
    return format(value, spec) if spec and isinstance(value, (int, float)) else ("" if value is None else str(value))


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--points", default=",".join(map(str, POINTS)))
    ap.add_argument("--solvers", default="socp", help="comma-separated: socp, scp (both on the same SOCP)")
    ap.add_argument("--scheme", default="collocation", choices=("collocation", "interpolation"))
    ap.add_argument("--discretisation", default="uniform", choices=("uniform", "selective"))
    ap.add_argument("--timeout", type=float, default=1800.0, help="seconds per child")
    ap.add_argument("--max-gb", type=float, default=12.0, help="resident memory cap per child")
    ap.add_argument("--out", default=None, help="write here instead of results/socp_memory")
    ap.add_argument("--child", nargs=4, metavar=("SOLVER", "N", "SCHEME", "DISCRETISATION"), help=argparse.SUPPRESS)
    args = ap.parse_args()
    if args.child:
        solver, n, scheme, discretisation = args.child
        print(json.dumps(child(solver, int(n), scheme, discretisation)))
        return
    rows = []
    for solver in args.solvers.split(","):
        for n in (int(p) for p in args.points.split(",")):
            row = one(solver, n, args.scheme, args.discretisation, args.timeout, args.max_gb * 1024.0)
            rows.append(row)
            print(json.dumps(row), file=sys.stderr, flush=True)
    df = pd.DataFrame(rows)
    cells = [[cell(r.get(c, ""), spec) for c, spec in COLUMNS] for r in rows]
    at = [r for r in rows if r.get("points") == 10000 and r.get("status") != "stopped"]
    verdict = "; ".join(f"{r['solver']} at N = 10,000: {r['peak above baseline [MB]']:.0f} MB above the baseline "
                        f"({'within' if r['peak above baseline [MB]'] <= MEMORY_TARGET_MB else 'OVER'} the "
                        f"{MEMORY_TARGET_MB:.0f} MB target)" for r in at)
    body = (f"Reference case (gsk_rb03a1, {args.discretisation} points, speed-dependent torque, full friction, "
            f"{args.scheme}); one fresh process per row. *peak above baseline*: the child's ru_maxrss during the "
            "timed solve above its resident set after the problem was built; *problem*: the problem's own resident "
            "footprint (IK, coefficients, MVC) and its build's peak, above the process before it. Build = the assembly of "
            "the rows and the conic data (counted in the computation time), solve = the rest (Clarabel included). "
            "Timings: one solve, indicative on a shared machine.\n\n"
            + markdown_table([c for c, _ in COLUMNS], cells) + (f"\n\n{verdict}." if verdict else ""))
    write_results("socp_memory", "socp: peak memory and time against N", body, df, script=Path(__file__).name,
                  out=args.out)


if __name__ == "__main__":
    main()
