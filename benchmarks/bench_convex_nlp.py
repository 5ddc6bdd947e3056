"""Speed of the convex and NLP solvers (issue 3): socp, scp and casadi at N = 527 on the convex
scenario (constant torque, Coulomb friction) and the full one (speed-dependent torque, full
friction). Run with `python benchmarks/bench_convex_nlp.py [--out DIR]` (writes
results/convex-nlp/convex-nlp.md and .csv, naming the commit).

"cold" = the first solve of a problem in this process (socp: assembling Clarabel's conic data of that
problem; casadi: building the NLP graph of that shape; scp: its socp start compiles); "warm" =
the median of repeated solves with the compiled problem cached. The libraries are warmed up on
a small one-joint problem first, so their import and first-call costs are not counted.
Targets: socp < 0.3 s, scp < 3 s, casadi < 3 s at N = 527."""

import argparse
import sys
from pathlib import Path

import pandas as pd

from totp_bench.evaluation.metrics import execution_time
from totp_bench.problem.scenario import Scenario, build
from totp_bench.reports.markdown import markdown_table
from totp_bench.solvers import make_solver
from totp_bench.caches import clear_all
from _bench import write_results

ONE_JOINT = Path(__file__).resolve().parents[1] / "tests" / "data" / "one_joint"
SCENARIOS = {"convex": Scenario(torque="constant", friction="coulomb"), "full": Scenario()}
TARGETS = {"socp": 0.3, "scp": 3.0, "casadi": 3.0}
REPEAT = 5


def cold(name, problem):
    clear_all()
    return make_solver(name).solve(problem)


def warm(name, problem):
    sols = [make_solver(name).solve(problem) for _ in range(REPEAT)]
    return sorted(sols, key=lambda s: s.computation_time)[len(sols) // 2]


def notes(sol) -> str:
    ex = sol.extras
    if sol.solver == "socp":
        return f"Clarabel {ex['clarabel_status']}, {ex['clarabel_iterations']} it., approx. {ex['approximation']}"
    if sol.solver == "scp":
        return f"{ex['iterations']} SCP it. ({ex['subproblems']} subproblems), converged {ex['converged']}"
    return (f"IPOPT {ex['ipopt_status']}, {ex['ipopt_iterations']} it.; warm start {ex['warm_start']} "
            f"{ex['warm_start_time']:.3f} s + graph {ex['graph_time']:.3f} s")


def row(scenario, mode, sol, T_ref):
    """(markdown table cells, csv row) of one solve."""
    T = execution_time(sol.s, sol.sd)
    total = sol.computation_time
    ok = "yes" if total < TARGETS[sol.solver] else "NO"
    cells = (scenario, sol.solver, mode, sol.status, str(sol.exact), f"{T:.7f}", f"{(T - T_ref) / T_ref:+.2e}",
             f"{sol.build_time:.3f}", f"{sol.solve_time:.3f}", f"{total:.3f}", ok, notes(sol))
    return cells, {"scenario": scenario, "solver": sol.solver, "mode": mode, "status": sol.status, "exact": sol.exact,
                  "T [s]": T, "T vs NI-like": (T - T_ref) / T_ref, "build [s]": sol.build_time,
                  "solve [s]": sol.solve_time, "total [s]": total, "< target": ok, "notes": notes(sol)}


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", default=None, help="write here instead of results/convex-nlp")
    out = ap.parse_args().out
    small = build(Scenario(robot=str(ONE_JOINT), torque="speed-dependent", friction="none",
                           discretisation="uniform", points=50))
    for name in TARGETS:
        make_solver(name).solve(small)
    cells, rows, summary = [], [], []
    for scenario, sc in SCENARIOS.items():
        problem = build(sc)
        ni = make_solver("ni-like").solve(problem)
        T_ni = execution_time(ni.s, ni.sd)
        Ts = {}
        for name in TARGETS:
            for mode, fn in (("cold", cold), ("warm", warm)):
                sol = fn(name, problem)
                Ts[name] = execution_time(sol.s, sol.sd)
                c, r = row(scenario, mode, sol, T_ni)
                cells.append(c)
                rows.append(r)
                print(" | ".join(c), file=sys.stderr, flush=True)
        summary.append(f"- {scenario} (N = {problem.N}): NI-like T = {T_ni:.7f} s; "
                       f"|scp - casadi| / casadi = {abs(Ts['scp'] - Ts['casadi']) / Ts['casadi']:.1e}; "
                       f"|socp - casadi| / casadi = {abs(Ts['socp'] - Ts['casadi']) / Ts['casadi']:.1e}")
    head = (f"cold: the first solve of the problem in this process (caches cleared); warm: the median of {REPEAT} "
            "solves with the compiled problem cached. Targets at N = 527: "
            + ", ".join(f"{k} < {v:g} s" for k, v in TARGETS.items()) + ".")
    write_results("convex-nlp", "socp, scp and casadi at N = 527",
                  head + "\n\n" + markdown_table(["scenario", "solver", "mode", "status", "exact", "T [s]", "T vs NI-like",
                                                   "build [s]", "solve [s]", "total [s]", "< target", "notes"], cells)
                  + "\n\n" + "\n".join(summary), pd.DataFrame(rows),
                  script=Path(__file__).name, out=out)


if __name__ == "__main__":
    main()
