"""Scaling of the continuous solvers with N (issue 3): computation time and execution time T for
N in {100, 250, 527, 1000, 2000} (selective discretisation targeted at N), on the convex scenario
(constant torque, Coulomb friction) and the full one (speed-dependent torque, full friction),
every solver in one process, side by side.

    python benchmarks/bench_scaling.py [--out results/scaling] [--repeat 3] [--rerun]

(without --rerun, runs already in OUT/results.csv are kept, not run again, as in `totp-bench compare`;
scaling.md says which)

Writes results.csv (the long format of `totp-bench compare`), scaling.md (the table, naming the
command and the commit) and figures/compute_time.png (log-log). Run it from the repository root."""

import argparse
from pathlib import Path

import pandas as pd

from totp_bench.atomic import write_text
from totp_bench.experiments.executors import InProcess
from totp_bench.experiments.jobs import Job
from totp_bench.experiments.sweep import run_sweep
from totp_bench.reports.figures import compute_time
from totp_bench.reports.markdown import header, table
from totp_bench.reports.tables import prepare
from _bench import source_line

SOLVERS = ("ni-like", "reachability", "toppra", "socp", "scp", "casadi")
POINTS = (100, 250, 527, 1000, 2000)
SCENARIOS = {"convex": ("constant", "coulomb"), "full": ("speed-dependent", "full")}


def scaling_table(df, torque, friction):
    sub = df[(df.torque == torque) & (df.friction == friction)]
    rows = []
    for solver in SOLVERS:
        g = sub[sub.solver == solver]
        r = {"solver": solver}
        for n in POINTS:
            h = g[g.points == n]
            ok = h[h.ok]
            r[f"N={n} time [s]"] = h.computation_time.median() if len(h) else float("nan")
            r[f"N={n} T [s]"] = ok.execution_time.mean() if len(ok) else float("nan")
        rows.append(r)
    return pd.DataFrame(rows)


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--out", default="results/scaling")
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--rerun", action="store_true", help="run every job again (else the rows already there are kept)")
    args = ap.parse_args()
    jobs = [Job(s, torque=t, friction=f, discretisation="selective", points=n, seed=r, tag="scaling")
            for (t, f) in SCENARIOS.values() for n in POINTS for s in SOLVERS for r in range(args.repeat)]
    store = run_sweep(jobs, args.out, InProcess(check=False), rerun=args.rerun)
    df = prepare(store.frame)
    parts = [header("Scaling with N: computation time (median) and execution time T"),
             source_line(Path(__file__).name) + (" Every run made by this call." if args.rerun else
                                                 " Rows already in results.csv were kept, not rerun.") + "\n"]
    for name, (t, f) in SCENARIOS.items():
        parts.append(f"## {name} scenario: torque {t}, friction {f}\n\n{table(scaling_table(df, t, f))}\n")
    write_text(Path(args.out) / "scaling.md", "\n".join(parts))
    (Path(args.out) / "figures").mkdir(parents=True, exist_ok=True)
    compute_time(df[(df.torque == "speed-dependent")], Path(args.out) / "figures")
    print("\n".join(parts))


if __name__ == "__main__":
    main()
