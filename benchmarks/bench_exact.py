"""Exact reachability (issue 9): where the greedy pass is not provably optimal, the interior point
and Lagrangian certificate of solvers/_kkt.py. Per case: the greedy pass alone (exact = False,
TOPP-RA's answer) and the full solver, median of REPEAT solves after WARMUP (numba compilation
not counted), against casadi's T (IPOPT, one solve).

Targets: T equal to casadi's to 1e-7 (relative) on every case; total time at most 5 ms at
N = 527 and 20 ms at N = 2000 on the reference.

Run: python benchmarks/bench_exact.py [--out DIR]   (writes results/exact/exact.md and exact.csv, naming
the commit)"""

import argparse
import statistics
import sys
from pathlib import Path

import pandas as pd

from totp_bench.evaluation.metrics import execution_time
from totp_bench.problem.scenario import Scenario, build
from totp_bench.reports.markdown import markdown_table
from totp_bench.solvers import make_solver
from _bench import write_results

CASES = {
    "reference, 527 selective": Scenario(),
    "reference, 2000 uniform": Scenario(discretisation="uniform", points=2000),
    "reference, 527 selective, interpolation": Scenario(scheme="interpolation"),
    "PUMA 560 tight corners, 60 uniform": Scenario(robot="puma560", path="puma560_tight_blends",
                                                   discretisation="uniform", points=60),
    "UR5 triangle, 200 uniform": Scenario(robot="ur5", path="ur5_triangle",
                                          discretisation="uniform", points=200),
    "xArm 7 square, 60 uniform": Scenario(robot="xarm7", path="xarm7_square",
                                          discretisation="uniform", points=60),
    "xArm 7 square, 527 selective": Scenario(robot="xarm7", path="xarm7_square"),
}
WARMUP = 3
REPEAT = 25


def timed(solver, problem):
    for _ in range(WARMUP):
        solver.solve(problem)
    sols = [solver.solve(problem) for _ in range(REPEAT)]
    return sols[-1], statistics.median(s.computation_time for s in sols)


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", default=None, help="write here instead of results/exact")
    out = ap.parse_args().out
    rows = []
    for name, sc in CASES.items():
        p = build(sc)
        greedy, t_greedy = timed(make_solver("reachability", {"exact": False}), p)
        exact, t_exact = timed(make_solver("reachability"), p)
        ref = make_solver("casadi").solve(p)
        T = execution_time(exact.s, exact.sd)
        rows.append({"case": name, "N": p.N, "scheme": p.scheme, "status": exact.status,
                     "T [s]": T, "T / casadi - 1": T / execution_time(ref.s, ref.sd) - 1,
                     "greedy T / T - 1": execution_time(greedy.s, greedy.sd) / T - 1,
                     "certified gap": exact.extras.get("optimality_gap", float("nan")),
                     "IP iterations": exact.extras.get("kkt_iterations", 0),
                     "greedy [ms]": 1e3 * t_greedy, "total [ms]": 1e3 * t_exact,
                     "casadi status": ref.status})
        print(rows[-1], file=sys.stderr)
    df = pd.DataFrame(rows)
    fmt = {"T [s]": "{:.9f}", "T / casadi - 1": "{:.1e}", "greedy T / T - 1": "{:.2e}", "certified gap": "{:.1e}",
           "greedy [ms]": "{:.2f}", "total [ms]": "{:.2f}"}
    lines = [f"Median of {REPEAT} solves after {WARMUP} warm-ups; settings: the defaults (the Settings dataclasses: "
             "`totp-bench settings reachability`, `totp-bench settings casadi`).", "",
             markdown_table(list(df.columns), [[fmt.get(c, "{}").format(r[c]) for c in df.columns]
                                               for _, r in df.iterrows()])]
    ref527 = df.iloc[0]["total [ms]"]
    ref2000 = df.iloc[1]["total [ms]"]
    worst = df["T / casadi - 1"].abs().max()
    lines += ["", f"Targets: |T / casadi - 1| <= 1e-7 on every case: {'met' if worst <= 1e-7 else 'NOT met'} "
              f"(worst {worst:.1e}); total <= 5 ms at N = 527: {'met' if ref527 <= 5 else 'NOT met'} ({ref527:.2f} ms); "
              f"<= 20 ms at N = 2000: {'met' if ref2000 <= 20 else 'NOT met'} ({ref2000:.2f} ms)."]
    write_results("exact", "Exact reachability: the greedy pass, the interior point and its certificate",
                  "\n".join(lines), df, script=Path(__file__).name, out=out)


if __name__ == "__main__":
    main()
