"""Scaling with N (issue 23, item 5): every non-learner solver at N = 100, 527, 2,000, 10,000,
50,000 and 100,000 points on the reference case (uniform discretisation, speed-dependent torque,
full friction, collocation), each (solver, N) in a fresh process, as a user's first run is:

- computation time (build + solve, the Solution's; the warm-up that loads the compiled code is
  load_time, apart, as in every run) and the problem's build time (IK, rows, MVC);
- peak memory: the child's peak resident set above its baseline after the problem is built (what
  the solver itself needs), and the problem's own footprint (the baseline above the interpreter);
- per-stage cost (computation time / N) and its ratio to the minimal per-stage loop of
  benchmarks/bench_reachability_scaling.py (the anchor: the same row arithmetic over both passes
  of reachability in one compiled loop), timed in the same child on the same problem;
- fitted exponents: the slope of log(time) against log(N) over 2,000-100,000, and the local
  exponents between neighbouring N.

A solver stops at the first N where it fails, runs out of the per-job time limit (--timeout, 300 s)
or passes the memory cap (--max-gb, 12 GB of resident memory, watched every 0.1 s): the larger N
are not tried, and the table says why it stopped. The grid solvers (nigm, grid-dp) run at M = 200
levels (N x (M + 1) cells within the grid bound at 100,000 points).

    python benchmarks/bench_scaling.py [--out results/scaling] [--points 100,527,...] [--solvers a,b]

Writes scaling.md, scaling.csv and figures/scaling.png (log-log computation time against N). Run
it from the repository root, on a quiet machine: the timings are one fresh process each."""

import argparse
import json
import math
import subprocess
import sys
import threading
import time
from pathlib import Path

import numpy as np
import pandas as pd

from _bench import peak_mb, rss_mb, watch_memory, write_results

SOLVERS = ("ni-like", "nigm", "grid-dp", "reachability", "toppra", "socp", "scp", "casadi")
POINTS = (100, 527, 2000, 10000, 50000, 100000)
LEVELS = 200
FIT_FROM = 2000


# --- the child: one (solver, N) in this fresh process ------------------------------------------
def child(solver: str, n: int) -> dict:
    import totp_bench  # noqa: F401  - the interpreter and the package: the baseline below the problem
    from totp_bench.evaluation.run import run
    from totp_bench.problem.scenario import Scenario, build
    from totp_bench.solvers import make_solver, solver_class
    start = rss_mb()
    t0 = time.perf_counter()
    problem = build(Scenario(discretisation="uniform", points=n))
    problem.mvc    # the MVC is part of the problem a solver is given (run() hands it over without its cache)
    build_s = time.perf_counter() - t0
    base = rss_mb()
    grid = solver_class(solver).capabilities.grid
    sv = make_solver(solver, {"levels": LEVELS} if grid else None)
    res = run(problem, sv, check=False)
    peak = peak_mb()
    from bench_reachability_scaling import time_minimal
    minimal = time_minimal(problem, 3)
    row = res.row
    return {"solver": solver, "points": n, "status": row["status"], "reason": row.get("reason", ""),
            "T": row["execution_time"], "computation_time": row["computation_time"], "build_time": row["build_time"],
            "solve_time": row["solve_time"], "load_time": row["load_time"], "problem_build_s": build_s,
            "problem_mb": base - start, "solver_peak_mb": max(peak - base, 0.0),
            "ip_iterations": res.solution.extras.get("kkt_iterations", ""), "minimal_loop_s": minimal}


# --- the parent -----------------------------------------------------------------------------------
def one(solver: str, n: int, timeout: float, max_mb: float) -> dict:
    proc = subprocess.Popen([sys.executable, __file__, "--child", solver, str(n)], stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True)
    state = {}
    watcher = threading.Thread(target=watch_memory, args=(proc, max_mb, state), daemon=True)
    watcher.start()
    t0 = time.perf_counter()
    try:
        out, err = proc.communicate(timeout=timeout)
    except subprocess.TimeoutExpired:
        proc.kill()
        proc.communicate()
        return {"solver": solver, "points": n, "status": "stopped", "reason": f"over the {timeout:g} s time limit"}
    wall = time.perf_counter() - t0
    if "killed" in state:
        return {"solver": solver, "points": n, "status": "stopped",
                "reason": f"over the memory cap ({state['killed']:.0f} MB resident > {max_mb:.0f} MB)"}
    if proc.returncode != 0:
        tail = " ".join(err.strip().splitlines()[-1:]) or f"exit {proc.returncode}"
        return {"solver": solver, "points": n, "status": "stopped", "reason": f"crashed: {tail}"}
    row = json.loads(out.strip().splitlines()[-1])
    row["process_wall_s"] = wall
    return row


def exponents(df: pd.DataFrame) -> pd.DataFrame:
    """Per solver: the fitted exponent over N >= FIT_FROM and the local ones between neighbours."""
    rows = []
    for solver, g in df[df.status.isin(["optimal", "feasible"])].groupby("solver", sort=False):
        g = g.sort_values("points")
        n, t = g.points.to_numpy(float), g.computation_time.to_numpy(float)
        fit = g.points >= FIT_FROM
        r = {"solver": solver, "largest N solved": int(n.max()),
             f"exponent over N >= {FIT_FROM}": (np.polyfit(np.log(n[fit]), np.log(t[fit]), 1)[0]
                                                if fit.sum() >= 2 else float("nan"))}
        for a, b, ta, tb in zip(n[:-1], n[1:], t[:-1], t[1:]):
            r[f"{int(a)}->{int(b)}"] = math.log(tb / ta) / math.log(b / a)
        rows.append(r)
    return pd.DataFrame(rows)


def figure(df: pd.DataFrame, out: Path):
    from totp_bench.reports.figures import legend_outside, plt, save_figure, solver_style
    fig, (ax, am) = plt.subplots(1, 2, figsize=(10.5, 3.8), layout="constrained")
    ok = df[df.status.isin(["optimal", "feasible"])]
    for solver, g in ok.groupby("solver", sort=False):
        g = g.sort_values("points")
        ax.plot(g.points, g.computation_time, label=solver, **solver_style(solver))
        am.plot(g.points, g.solver_peak_mb.clip(lower=1.0), label=solver, **solver_style(solver))
    n = np.array([min(POINTS), max(POINTS)], float)
    ax.plot(n, 1e-5 * n / n[0], color="0.6", lw=0.8, ls=":", label="slope 1")
    for a, label in ((ax, "computation time [s]"), (am, "peak memory above the problem [MB]")):
        a.set_xscale("log"), a.set_yscale("log"), a.set_xlabel("N points"), a.set_ylabel(label)
        a.grid(True, which="both", alpha=0.3)
    legend_outside(am)
    fig.suptitle("Scaling with N: gsk_rb03a1, stadium-100x200, uniform, collocation, speed-dependent torque, "
                 "full friction; one fresh process per point", fontsize=9)
    (out / "figures").mkdir(parents=True, exist_ok=True)
    save_figure(fig, out / "figures" / "scaling.png")


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--child", nargs=2, metavar=("SOLVER", "N"), help=argparse.SUPPRESS)
    ap.add_argument("--out", default=None)
    ap.add_argument("--solvers", default=",".join(SOLVERS))
    ap.add_argument("--points", default=",".join(map(str, POINTS)))
    ap.add_argument("--timeout", type=float, default=300.0)
    ap.add_argument("--max-gb", type=float, default=12.0)
    a = ap.parse_args()
    if a.child:
        print(json.dumps(child(a.child[0], int(a.child[1])), default=str))
        return
    rows = []
    for solver in a.solvers.split(","):
        for n in map(int, a.points.split(",")):
            row = one(solver, n, a.timeout, a.max_gb * 1024)
            rows.append(row)
            print(json.dumps(row, default=str), flush=True)
            if row["status"] not in ("optimal", "feasible"):
                break          # this solver stops here: the larger N are not tried
    df = pd.DataFrame(rows)
    for col in ("computation_time", "solver_peak_mb", "problem_mb", "T", "ip_iterations"):
        df[col] = pd.to_numeric(df.get(col), errors="coerce")
    df["per_stage_us"] = 1e6 * df.computation_time / df.points
    df["x_minimal_loop"] = df.computation_time / pd.to_numeric(df.get("minimal_loop_s"), errors="coerce")
    from totp_bench.reports.markdown import table
    shown = df[["solver", "points", "status", "computation_time", "per_stage_us", "solver_peak_mb", "problem_mb", "T",
                "ip_iterations", "x_minimal_loop", "reason"]]
    out = Path(a.out) if a.out else Path(__file__).resolve().parents[1] / "results" / "scaling"
    body = ("Each row one fresh process: computation time [s] (build + solve), per stage [us], the solver's peak "
            "resident memory above the built problem [MB], the problem's own [MB], T [s]. A solver stops at the first "
            f"N it does not solve within {a.timeout:g} s and {a.max_gb:g} GB (reason). Grid solvers at M = {LEVELS}.\n\n"
            + table(shown) + "\n\n## Fitted exponents of the computation time\n\n" + table(exponents(df))
            + "\n\n![scaling](figures/scaling.png)\n")
    write_results("scaling", "Scaling with N, every non-learner solver, 100 to 100,000 points", body, df,
                  script=Path(__file__).name, out=out)
    figure(df, out)


if __name__ == "__main__":
    main()
