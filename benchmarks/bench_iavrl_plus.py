"""What iavrl-plus's exploration settings do (docs/iavrl-plus.md, "What the exploration setting
does"): on the reference problem (527 selective points, speed-dependent torque, full friction),
527 x 2000 with prior knowledge, each (epsilon, explore_pick, patience) of VARIANTS over its seeds;
return as % of grid-dp's max-return optimum on the same grid, computation time = build + solve
(numba compilation excluded by a warm-up run), one core.

Run: python benchmarks/bench_iavrl_plus.py [--seeds 3] [--all-seeds 10] [--out DIR]   (writes
results/iavrl-plus/iavrl-plus.md, the table, and iavrl-plus.csv, one row per run, naming the commit;
the two rows of VARIANTS marked True run --all-seeds seeds, the others --seeds)"""

import argparse
import statistics
from pathlib import Path

import numpy as np
import pandas as pd

from totp_bench.problem.scenario import Scenario, build
from totp_bench.reports.markdown import markdown_table
from totp_bench.solvers import make_solver
from _bench import write_results

LEVELS = 2000
VARIANTS = [  # (label, settings over the defaults, all seeds?)
    ('0.4, "highest" (issue 4\'s default)', {"epsilon": 0.4, "explore_pick": "highest"}, True),
    ('0.4, "highest", patience 600', {"epsilon": 0.4, "explore_pick": "highest", "patience": 600}, False),
    ('0.4, "above-best"', {"epsilon": 0.4, "explore_pick": "above-best"}, False),
    ('0.05, "above-best"', {"epsilon": 0.05, "explore_pick": "above-best"}, False),
    ('0.02, "above-best"', {"epsilon": 0.02, "explore_pick": "above-best"}, False),
    ('0.02, "highest"', {"epsilon": 0.02, "explore_pick": "highest"}, False),
    ('0.0125, "above-best"', {"epsilon": 0.0125, "explore_pick": "above-best"}, False),
    ('0.01, "above-best" (default)', {}, True),
]


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", type=int, default=3, help="seeds of the other rows")
    ap.add_argument("--all-seeds", type=int, default=10, help="seeds of the issue-4 default and the default")
    ap.add_argument("--out", default=None, help="write here instead of results/iavrl-plus")
    a = ap.parse_args()
    problem = build(Scenario())
    G = float(np.sum(make_solver("grid-dp", {"levels": LEVELS}).solve(problem).sd))
    make_solver("iavrl-plus", {"levels": LEVELS, "max_episodes": 3}).solve(problem)   # compile
    runs, cells = [], []
    for label, over, every in VARIANTS:
        seeds = a.all_seeds if every else a.seeds
        mine = []
        for seed in range(seeds):
            sol = make_solver("iavrl-plus", {"levels": LEVELS, "prior": True, "seed": seed, **over}).solve(problem)
            ex = sol.extras
            mine.append({"variant": label, "seed": seed, "status": sol.status,
                         "return % of grid-dp": 100 * float(np.sum(sol.sd)) / G if sol.ok else float("nan"),
                         "computation time [s]": sol.computation_time, "episodes": ex["episodes"],
                         "converged": ex["converged"], "convergence episode": ex["convergence_episode"]})
            print(mine[-1], flush=True)
        runs += mine
        pct = [r["return % of grid-dp"] for r in mine if r["status"] in ("optimal", "feasible")]
        t = [r["computation time [s]"] for r in mine]
        conv = [r["convergence episode"] for r in mine if r["converged"]]
        cells.append((label, f"0-{seeds - 1}",
                      f"{statistics.mean(pct):.2f} ({min(pct):.2f})" if pct else "no feasible run",
                      f"{statistics.mean(t):.2f} ({min(t):.2f}-{max(t):.2f})", f"{len(conv)}/{seeds}",
                      f"{min(conv):,}-{max(conv):,}" if conv else "-"))
    table = markdown_table(["epsilon, explore_pick", "seeds", "return % mean (worst)", "time [s] mean (min-max)",
                            "converged", "convergence episode (min-max)"], cells)
    write_results("iavrl-plus", "iavrl-plus: the exploration settings, 527 x 2000 with prior",
                  f"Reference problem, grid-dp's optimum G = {G:.4f} on the same grid; iavrl-plus defaults but the "
                  "settings named; one core.\n\n" + table, pd.DataFrame(runs),
                  script=Path(__file__).name, out=a.out)


if __name__ == "__main__":
    main()
