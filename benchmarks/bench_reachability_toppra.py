"""Speed of the exact reachability solver against toppra (issue 3), side by side in one process on
the same gridpoints: the convex scenario (constant torque, Coulomb friction; toppra exact) and the
full one (speed-dependent torque, full friction; toppra on its conservative approximation) at
N = 527. Median of REPEAT solves after WARMUP solves (numba compilation and toppra's imports are
not counted). Run with `python benchmarks/bench_reachability_toppra.py [--out DIR]` (writes
results/reachability-toppra/reachability-toppra.md and .csv, naming the commit).

Target: reachability / toppra <= 1 on the convex scenario (total time), a few milliseconds."""

import argparse
import statistics
from pathlib import Path

import pandas as pd

from totp_bench.evaluation.metrics import execution_time
from totp_bench.problem.scenario import Scenario, build
from totp_bench.reports.markdown import markdown_table
from totp_bench.solvers import make_solver
from _bench import write_results

SCENARIOS = {"convex": Scenario(torque="constant", friction="coulomb"), "full": Scenario()}
SOLVERS = ("reachability", "toppra")
WARMUP = 3
REPEAT = 25


def timed(name, problem):
    """(last solution, median solve time, median total time) over REPEAT solves."""
    solver = make_solver(name)
    for _ in range(WARMUP):
        solver.solve(problem)
    sols = [solver.solve(problem) for _ in range(REPEAT)]
    return (sols[-1], statistics.median(s.solve_time for s in sols),
            statistics.median(s.computation_time for s in sols))


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", default=None, help="write here instead of results/reachability-toppra")
    out = ap.parse_args().out
    rows, cells, ratios = [], [], {}
    for key, sc in SCENARIOS.items():
        problem = build(sc)
        res = {name: timed(name, problem) for name in SOLVERS}
        for name, (sol, solve, total) in res.items():
            T = execution_time(sol.s, sol.sd) if sol.ok else float("nan")
            cells.append((key, problem.N, name, sol.status, sol.exact, f"{T:.7f}", f"{solve * 1e3:.2f}",
                          f"{total * 1e3:.2f}"))
            rows.append({"scenario": key, "N": problem.N, "solver": name, "status": sol.status, "exact": sol.exact,
                         "T [s]": T, "solve [ms]": solve * 1e3, "total [ms]": total * 1e3})
        (r, rs, rt), (t, ts, tt) = res["reachability"], res["toppra"]
        ratios[key] = (rs / ts, rt / tt,
                       execution_time(t.s, t.sd) / execution_time(r.s, r.sd) - 1 if r.ok and t.ok else float("nan"))
    lines = [markdown_table(["scenario", "N", "solver", "status", "exact", "T [s]", "solve [ms]", "total [ms]"], cells),
             "", markdown_table(["scenario", "reachability / toppra (solve)", "reachability / toppra (total)",
                                 "T_toppra / T_reach - 1"],
                                [(key, f"{rs:.3f}", f"{rt:.3f}", f"{dT:.2e}") for key, (rs, rt, dT) in ratios.items()])]
    verdict = "met" if ratios["convex"][1] <= 1 else "NOT met"
    lines += ["", f"Target reachability / toppra <= 1 (convex, total): {verdict}"]
    write_results("reachability-toppra", "reachability against toppra, same process, same gridpoints",
                  f"Median of {REPEAT} solves after {WARMUP} warm-ups.\n\n" + "\n".join(lines), pd.DataFrame(rows),
                  script=Path(__file__).name, out=out)


if __name__ == "__main__":
    main()
