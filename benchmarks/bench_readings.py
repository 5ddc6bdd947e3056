"""The measured effect of the learners' readings of the paper (docs/rl-readings.md, issue 12):
one long run per case with step 9 switched off (patience = 0), the step-9 tests applied afterwards
to its learning curve (an exploitation does not learn, so stopping earlier changes nothing before
the stop). Run with `python benchmarks/bench_readings.py [--seeds 2] [--jobs 2] [--out DIR]`;
per case, the first successful episode and the convergence episode of each test and window, as
ratios to the paper's Tables 1 and 3, and the return at the stop as % of the best exploitation
(writes results/readings/readings.md and readings.csv, naming the commit)."""

import argparse
import multiprocessing as mp
from pathlib import Path

import numpy as np
import pandas as pd

from totp_bench.problem.scenario import Scenario, build
from totp_bench.reports.markdown import markdown_table
from totp_bench.solvers import make_solver
from _bench import write_results

PAPER = {  # (torque, M, prior): (first successful episode, convergence episode) of IAVRL, Tables 1 and 3
    ("speed-dependent", 500, True): (6703.2, 6772.3), ("speed-dependent", 500, False): (9298.7, 9826.4),
    ("speed-dependent", 2000, True): (23129.7, 23978.1), ("speed-dependent", 2000, False): (32231.1, 33850.8),
    ("constant", 500, False): (7037.3, 7436.5), ("constant", 2000, False): (24962.0, 26084.6)}
WINDOWS = (("unchanged", 3), ("unchanged", 10), ("unchanged", 20), ("no-better", 20), ("no-better", 50),
           ("no-better", 200))


def stop(ep, ret, mode, patience):
    """(convergence episode, return at the stop) of a step-9 test on a learning curve, or None."""
    last, same, start, best, since, best_ep = None, 0, None, -1.0, 0, None
    for e, r in zip(ep, ret):
        ok = np.isfinite(r)
        if mode == "unchanged":
            same, start = (same + 1, start) if ok and r == last else (0, e)
            last = r
            if ok and same >= patience:
                return start, r
        else:
            if ok and r > best:
                best, best_ep, since = r, e, 0
            else:
                since += 1
            if best >= 0 and since >= patience and ok:
                return best_ep, r
    return None


def case(args):
    torque, M, prior, test, seed, budget = args
    problem = build(Scenario(torque=torque))
    sol = make_solver("iavrl", {"levels": M, "prior": prior, "terminal_test": test, "seed": seed, "patience": 0,
                                "max_episodes": budget}).solve(problem)
    ep, ret = sol.extras["learning_curve"]
    return args, sol.extras["first_success_episode"], sol.extras["terminal_start"], ep, ret, sol.computation_time


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", type=int, default=2)
    ap.add_argument("--jobs", type=int, default=2)
    ap.add_argument("--out", default=None, help="write here instead of results/readings")
    a = ap.parse_args()
    cases = [(t, M, prior, "actions", seed, 40_000 if M == 500 else 120_000) for (t, M, prior) in PAPER
             for seed in range(a.seeds)]
    cases += [("speed-dependent", M, True, "states", 0, 40_000 if M == 500 else 120_000) for M in (500, 2000)]
    with mp.get_context("spawn").Pool(a.jobs) as pool:
        results = pool.map(case, cases)
    rows, cells_rows = [], []   # the csv's rows, the markdown table's
    for (t, M, prior, test, seed, budget), first, kT, ep, ret, secs in results:
        pf, pc = PAPER[(t, M, prior)]
        best = np.nanmax(ret) if np.isfinite(ret).any() else np.nan
        cells, row = [], {"torque": t, "M": M, "prior": prior, "terminal_test": test, "seed": seed, "budget": budget,
                          "terminal from": kT, "first success": first, "paper first success": pf,
                          "paper convergence": pc, "computation time [s]": secs}
        for mode, p in WINDOWS:
            got = stop(ep, ret, mode, p)
            cells.append(f"{got[0]:,} ({got[0] / pc:.2f}x, {100 * got[1] / best:.1f} %)" if got else f"none in {budget:,}")
            row[f"{mode} {p}: convergence"] = got[0] if got else None
            row[f"{mode} {p}: return % of best"] = 100 * got[1] / best if got else None
        rows.append(row)
        fs = f"{first:,} ({first / pf:.2f}x)" if first else "none"
        cells_rows.append((t, M, prior, test, seed, str(kT), fs, *cells))
    table = markdown_table(["torque", "M", "prior", "terminal_test", "seed", "terminal from", "first success (x paper)",
                            *(f"{m} {p}" for m, p in WINDOWS)], cells_rows)
    write_results("readings", "The step-9 tests on IAVRL's learning curves, against the paper's Tables 1 and 3",
                  "One run per case (iavrl defaults, patience = 0, the budget of episodes below), the step-9 tests "
                  "applied afterwards; a cell: convergence episode (x the paper's, return at the stop as % of the "
                  "best exploitation). Budgets: 40,000 episodes at M = 500, 120,000 at M = 2000.\n\n"
                  + table, pd.DataFrame(rows), script=Path(__file__).name, out=a.out)


if __name__ == "__main__":
    main()
