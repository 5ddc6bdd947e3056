"""Learner and grid-optimum figures (issues 4 and 12) on the reference problem (527 selective
points, speed-dependent torque, full friction). Run with
`python benchmarks/bench_learners.py [--seeds 10] [--iql-episodes 500000] [--out DIR]` (writes
results/learners/learners.md, the tables, and learners.csv, one row per run, naming the commit).

Targets (issue 12): grid-dp on 527 x 2000 at most 0.15 s; iql, 500,000 episodes on 527 x 2000 at
most 15 s on one core (printed with its ns per step); iavrl-plus on 527 x 2000 with prior at least
99.7 % of grid-dp's return on the mean of the seeds, every seed at least 99.5 %, at most 1 s; iavrl
with its defaults (convergence and first success against the paper: benchmarks/bench_readings.py).
Computation time = build (prior knowledge, tables) + solve (learning); numba compilation is
excluded by a warm-up run."""

import argparse
import statistics
from pathlib import Path

import numpy as np
import pandas as pd

from totp_bench.evaluation.metrics import execution_time
from totp_bench.problem.scenario import Scenario, build
from totp_bench.reports.markdown import markdown_table
from totp_bench.solvers import make_solver
from _bench import write_results


def table(title, header, rows) -> str:
    return f"## {title}\n\n" + markdown_table(header, [[str(x) for x in r] for r in rows]) + "\n"


def run_rows(label, runs, grid_return):
    """One csv row per run: what the tables average."""
    return [{"run": label, "seed": k, "status": sol.status,
             "computation time [s]": sol.computation_time, "solve [s]": sol.solve_time,
             "return % of grid-dp": 100 * np.sum(sol.sd) / grid_return if sol.ok else float("nan"),
             "T [s]": execution_time(sol.s, sol.sd) if sol.ok else float("nan"),
             "episodes": sol.extras["episodes"], "first success": sol.extras["first_success_episode"],
             "converged": sol.extras["converged"], "convergence episode": sol.extras["convergence_episode"],
             "steps": sol.extras.get("steps")} for k, sol in enumerate(runs)]


def grid_dp_figures(problem, levels, repeat=5):
    """(solution, median solve time) of grid-dp for max return and for min time."""
    out = {}
    for objective in ("return", "time"):
        solver = make_solver("grid-dp", {"levels": levels, "objective": objective})
        times = []
        for _ in range(repeat):
            sol = solver.solve(problem)
            times.append(sol.computation_time)
        out[objective] = (sol, statistics.median(times))
    return out


def learner_runs(problem, name, levels, seeds, **settings):
    """One row of figures per seed: computation time, return, the Table 1/3 columns, memory."""
    make_solver(name, {"levels": levels, "max_episodes": 3, **settings}).solve(problem)   # compile
    runs = []
    for seed in range(seeds):
        sol = make_solver(name, {"levels": levels, "seed": seed, **settings}).solve(problem)
        runs.append(sol)
        ex = sol.extras
        print(f"  {name} {levels} {settings} seed {seed}: {sol.status} {sol.computation_time:.2f} s, "
              f"G = {np.sum(sol.sd):.4f}, episodes {ex['episodes']}, first {ex['first_success_episode']}, "
              f"converged {ex['converged']} at {ex['convergence_episode']}", flush=True)
    return runs


def summary(runs, grid_return):
    ok = [r for r in runs if r.ok]
    ex = [r.extras for r in runs]
    first = [e["first_success_episode"] for e in ex if e["first_success_episode"] is not None]
    conv = [e["convergence_episode"] for e in ex if e["converged"]]
    return {"time": statistics.mean(r.computation_time for r in runs),
            "solve": statistics.mean(r.solve_time for r in runs),
            "pct": statistics.mean(100 * np.sum(r.sd) / grid_return for r in ok) if ok else float("nan"),
            "T": statistics.mean(execution_time(r.s, r.sd) for r in ok) if ok else float("nan"),
            "episodes": statistics.mean(e["episodes"] for e in ex),
            "first": statistics.mean(first) if first else "-",
            "converged": f"{len(conv)}/{len(runs)}",
            "conv": statistics.mean(conv) if conv else "-",
            "q_entries": max(e["q_entries"] for e in ex), "q_mb": max(e["q_bytes"] + e["summary_bytes"] for e in ex) / 1e6}


def learner_row(label, s):
    fmt = lambda v, f: f % v if isinstance(v, (int, float)) else v
    return (label, f"{s['time']:.2f}", f"{s['pct']:.2f}", f"{s['T']:.4f}", fmt(s["episodes"], "%.0f"), fmt(s["first"], "%.1f"),
            s["converged"], fmt(s["conv"], "%.1f"), f"{s['q_entries']:,}", f"{s['q_mb']:.0f}")


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", type=int, default=10)
    ap.add_argument("--iql-episodes", type=int, default=500_000)
    ap.add_argument("--out", default=None, help="write here instead of results/learners")
    args = ap.parse_args()
    problem = build(Scenario())
    dp = {M: grid_dp_figures(problem, M) for M in (500, 2000)}
    parts = [table("grid-dp on the reference problem (median of 5 runs, build + solve)",
                   ("grid", "objective", "time [s]", "return G", "execution time T [s]", "target"),
                   [(f"527 x {M}", obj, f"{t:.3f}", f"{np.sum(sol.sd):.4f}", f"{execution_time(sol.s, sol.sd):.5f}",
                     "<= 0.15 s" if M == 2000 else "") for M in dp for obj, (sol, t) in dp[M].items()])]
    G = {M: np.sum(dp[M]["return"][0].sd) for M in dp}

    rows, per_run = [], []
    for name, M, prior in (("iavrl-plus", 2000, True), ("iavrl", 2000, True), ("iavrl", 2000, False),
                           ("iavrl", 500, True), ("iavrl", 500, False)):
        runs = learner_runs(problem, name, M, args.seeds, prior=prior)
        s = summary(runs, G[M])
        worst = min(100 * np.sum(r.sd) / G[M] for r in runs if r.ok) if any(r.ok for r in runs) else float("nan")
        label = f"{name} 527 x {M}, {'prior' if prior else 'no prior'}"
        rows.append(learner_row(f"{label} (worst seed {worst:.2f} %)", s))
        per_run += run_rows(label, runs, G[M])
    iql = learner_runs(problem, "iql", 2000, 1, max_episodes=args.iql_episodes, patience=0)[0]
    rows.append(learner_row(f"iql 527 x 2000, all {args.iql_episodes:,} episodes (1 seed): "
                            f"{1e9 * iql.solve_time / iql.extras['steps']:.0f} ns a step", summary([iql], G[2000])))
    per_run += run_rows(f"iql 527 x 2000, prior, all {args.iql_episodes:,} episodes", [iql], G[2000])
    parts.append(table(f"Learners on the reference problem (means over {args.seeds} seeds; return as % of grid-dp's "
                       "max-return optimum on the same grid)",
                       ("run", "computation time [s]", "return % of grid-dp", "T [s]", "episodes", "first success",
                        "converged", "convergence episode", "Q entries (max)", "Q store + summaries [MB]"), rows))
    write_results("learners", "Learners and the grid optimum on the reference problem",
                  "One core; computation time = build + solve, numba compilation excluded by a warm-up run.\n\n"
                  + "\n".join(parts), pd.DataFrame(per_run), script=Path(__file__).name, out=args.out)


if __name__ == "__main__":
    main()
