"""Can any reading of the prior knowledge make it help IAVRL? (issue 19: the paper's finding "prior
knowledge cuts IAVRL's computation time by 27-38 %", section 6.3 / Table 4, before calling it
refuted.) IAVRL on the reference case under speed-dependent limits (the paper's Table 3 setting),
at M = 500 and 2000, seeds 0..SEEDS-1, without prior knowledge and with it under each reading of
section 5.1 step 3 / 6.1 (solvers/_grid.PriorReading and the magnitudes):
- the paper's reading (our default): NIGM under constant limits on the learner's grid, every action
  step of it before the terminal set gets +-(sd_k + sd_{k+1}) (x 1 / 1.25), terminal test "actions";
- the terminal set read literally (terminal_test = "states");
- which actions get the prior: only the positive ones, or none (the terminal set alone);
- its magnitude: x 25 (IQL's) and x 0.1;
- the limits NIGM plans under: the active (speed-dependent) ones;
- the prior's own grid: NIGM on M / 4 and 4 M levels, floored onto the learner's.
Under the active limits the whole NIGM trajectory is feasible, so the terminal set is the whole
path and the first episode already succeeds with NIGM's return: a degenerate reading, reported.

Run: python benchmarks/bench_prior_readings.py [--seeds 3] [--jobs 2]
(writes results/readings/prior.csv and prior.md: per reading and M, the mean over seeds of the
convergence episode, computation time and return, and their ratio to the run without prior)."""

import argparse
import multiprocessing as mp

import pandas as pd

from _bench import write_results

READINGS = {   # label: settings overrides of iavrl (M-dependent ones as functions of M)
    "no prior": {"prior": False},
    "paper (default)": {},
    "terminal set: states": {"terminal_test": "states"},
    "prior on + actions only": {"prior_actions": "positive"},
    "no prior Q (terminal set only)": {"prior_actions": "none"},
    "magnitude x 25": {"prior_reward": 25.0, "prior_penalty": 25.0},
    "magnitude x 0.1": {"prior_reward": 0.1, "prior_penalty": 0.125},
    "NIGM under the active limits": {"prior_limits": "active"},
    "NIGM on M/4 levels": {"prior_levels": lambda M: M // 4},
    "NIGM on 4 M levels": {"prior_levels": lambda M: 4 * M},
}
LEVELS = (500, 2000)


def case(args):
    label, M, seed = args
    from totp_bench.evaluation.metrics import metrics
    from totp_bench.problem.scenario import Scenario, build
    from totp_bench.solvers import make_solver
    problem = build(Scenario())   # speed-dependent torque, full friction, 527 selective points
    over = {k: (v(M) if callable(v) else v) for k, v in READINGS[label].items()}
    sol = make_solver("iavrl", {"levels": M, "seed": seed, **over}).solve(problem)
    ex = sol.extras
    return {"reading": label, "M": M, "seed": seed, "status": sol.status, "converged": ex.get("converged"),
            "first_success_episode": ex.get("first_success_episode"),
            "convergence_episode": ex.get("convergence_episode"), "computation_time": sol.computation_time,
            "return": metrics(sol).ret if sol.ok else None, "terminal_start": ex.get("terminal_start"),
            "best_exploitation_return": ex.get("best_exploitation_return")}


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", type=int, default=3)
    ap.add_argument("--jobs", type=int, default=2)
    a = ap.parse_args()
    cases = [(label, M, seed) for M in LEVELS for label in READINGS for seed in range(a.seeds)]
    with mp.get_context("spawn").Pool(a.jobs) as pool:
        rows = pool.map(case, cases)
    df = pd.DataFrame(rows)
    ok = df[df["status"].isin(["optimal", "feasible"])]
    g = df.groupby(["M", "reading"], sort=False)
    table = pd.DataFrame({
        "runs ok": g["status"].apply(lambda s: f"{s.isin(['optimal', 'feasible']).sum()}/{len(s)}"),
        "converged": g["converged"].apply(lambda s: f"{int((s == True).sum())}/{len(s)}"),  # noqa: E712
        "first success": g["first_success_episode"].mean(),
        "convergence ep.": g["convergence_episode"].mean(),
        "comp. time [s]": g["computation_time"].mean(),
        "return (ok runs)": ok.groupby(["M", "reading"], sort=False)["return"].mean(),
    }).reset_index()
    base = table[table["reading"] == "no prior"].set_index("M")
    for col, name in (("comp. time [s]", "comp. time vs no prior [%]"),
                      ("convergence ep.", "convergence vs no prior [%]"),
                      ("return (ok runs)", "return vs no prior [%]")):
        table[name] = [100.0 * (v / base.loc[M, col] - 1.0) for M, v in zip(table["M"], table[col])]
    body = ("Reference case (527 selective points, speed-dependent torque, full friction), IAVRL defaults but "
            f"the reading named, seeds 0-{a.seeds - 1}; means over the seeds (return over the runs whose final "
            "exploitation is feasible). Negative % = less than without prior knowledge. The paper (Table 4): "
            "prior knowledge cuts IAVRL's computation time by 27-38 % and raises its return.\n\n<!-- table -->\n"
            + table.to_markdown(index=False, floatfmt=".4g") + "\n<!-- end table -->")
    write_results("readings", "Readings of the prior knowledge, IAVRL", body, frame=df, name_as="prior")

if __name__ == "__main__":
    main()
