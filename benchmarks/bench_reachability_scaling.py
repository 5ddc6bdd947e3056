"""Scaling of reachability with N against a minimal per-stage loop (issue 23 item 1), side by side
in one process: the reference robot and path, uniform discretisation at N in POINTS, plus the
reference case (527 selective points), speed-dependent torque and full friction, collocation.

The minimal loop (minimal_loop, numba, cache=True) does the row arithmetic of both passes and
nothing else: per stage, every upper and lower u-bound row of the point evaluated at a state
(min and max), backwards and then forwards; its time is the anchor (the issue's target:
reachability within 20x of it at N = 527 and 2,000, at most 1 ms on the reference case; a fitted
exponent of at most 1.1 over 2,000-100,000).

Warm timings: every solve on problem.uncached() (the rows are built in the timed solve, as in
a sweep), the minimum of REPEAT solves after one warm-up (the machine is shared: the minimum is
the least noisy statistic); the per-phase split is that of the fastest solve (wrappers around the
phases' functions, so the split adds a few microseconds of its own). Writes
results/reachability_scaling/reachability_scaling.md and .csv (--out elsewhere).

    python benchmarks/bench_reachability_scaling.py [--out DIR] [--points 100 527 ...] [--repeat 5]"""

import argparse
import math
import time
from pathlib import Path

import numpy as np
import pandas as pd
from numba import njit

import totp_bench.problem.constraints as constraints
import totp_bench.solvers._kkt as kkt
import totp_bench.solvers.reachability as reach
from totp_bench.problem.profile import execution_time
from totp_bench.problem.scenario import Scenario, build
from totp_bench.reports.markdown import markdown_table
from totp_bench.solvers import make_solver
from totp_bench.solvers._controllable import row_tables
from _bench import time_calls, write_results

POINTS = (100, 527, 2000, 10000, 50000, 100000)
REPEAT = 5
FIT = (2000, 100000)   # the range of the fitted exponent


@njit(cache=True)
def minimal_loop(s, up, nup, lo, nlo, ybar):
    """The row arithmetic of both passes and nothing else: backwards, per point, the upper and
    lower rows of the point at the state (min P, max Q) and the step to the previous point; then
    forwards the same at the greedy state. Returns a checksum (so nothing is optimised away)."""
    N = s.size
    x = np.zeros(N)
    for k in range(N - 2, -1, -1):      # backward pass
        y = math.sqrt(x[k + 1])
        p = math.inf
        q = -math.inf
        for i in range(nup[k]):
            p = min(p, (up[k, i, 0] * y + up[k, i, 1]) * y + up[k, i, 2])
        for i in range(nlo[k]):
            q = max(q, (lo[k, i, 0] * y + lo[k, i, 1]) * y + lo[k, i, 2])
        x[k] = min(ybar[k] * ybar[k], max(0.0, x[k + 1] - 2.0 * (s[k + 1] - s[k]) * q + 1e-3 * (p - q)))
    acc = 0.0
    xf = 0.0
    for k in range(N - 1):              # forward pass
        y = math.sqrt(xf)
        p = math.inf
        for i in range(nup[k]):
            p = min(p, (up[k, i, 0] * y + up[k, i, 1]) * y + up[k, i, 2])
        xf = min(x[k + 1], max(0.0, xf + 2.0 * (s[k + 1] - s[k]) * p))
        acc += xf
    return acc


# --- the per-phase timer --------------------------------------------------------------------
PHASES = {reach: ("row_tables", "controllable_sets", "greedy_forward", "upper_profile", "polish", "verify_steps"),
          kkt: ("select_rows", "interior_point", "max_point_rows", "lagrangian_bound")}
_acc = {}


def install_timers():
    for mod, names in PHASES.items():
        for n in names:
            time_calls(mod, n, _acc)
    time_calls(constraints, "_point_rows", _acc)
    orig = constraints.ConstraintRows.stages

    def stages(self):
        t = time.perf_counter()
        try:
            return orig(self)
        finally:
            _acc["stages"] = _acc.get("stages", 0.0) + time.perf_counter() - t
    constraints.ConstraintRows.stages = stages


def time_minimal(problem, repeat):
    t = row_tables(problem.constraints.point_rows())
    args = (problem.s, t.up, t.nup, t.lo, t.nlo, problem.sd_velocity_limit)
    minimal_loop(*args)
    best = math.inf
    for _ in range(max(repeat, 3) * 4):
        t0 = time.perf_counter()
        minimal_loop(*args)
        best = min(best, time.perf_counter() - t0)
    return best


def time_reach(problem, repeat):
    solver = make_solver("reachability")
    solver.solve(problem.uncached())
    best = None
    for _ in range(repeat):
        _acc.clear()
        q = problem.uncached()
        t0 = time.perf_counter()
        sol = solver.solve(q)
        dt = time.perf_counter() - t0
        if best is None or dt < best[0]:
            best = (dt, dict(_acc), sol)
    return best


def exponent(df, col):
    sub = df[(df.N >= FIT[0]) & (df.N <= FIT[1]) & (df.case == "uniform")]
    if len(sub) < 2:
        return float("nan")
    return float(np.polyfit(np.log(sub.N), np.log(sub[col]), 1)[0])


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", default=None, help="write here instead of results/reachability_scaling")
    ap.add_argument("--points", type=int, nargs="*", default=list(POINTS))
    ap.add_argument("--repeat", type=int, default=REPEAT)
    args = ap.parse_args()
    install_timers()
    cases = [("reference", Scenario())] + [("uniform", Scenario(discretisation="uniform", points=n))
                                           for n in args.points]
    rows = []
    for case, sc in cases:
        problem = build(sc)
        repeat = args.repeat if problem.N <= 10000 else max(2, args.repeat // 2)
        t_min = time_minimal(problem, repeat)
        dt, phases, sol = time_reach(problem, repeat)
        rows.append({"case": case, "N": problem.N, "status": sol.status,
                     "T [s]": execution_time(sol.s, sol.sd) if sol.ok else float("nan"),
                     "IP iterations": sol.extras.get("kkt_iterations", 0),
                     "minimal [ms]": 1e3 * t_min, "reachability [ms]": 1e3 * dt, "ratio": dt / t_min,
                     "ns/stage (minimal)": 1e9 * t_min / (problem.N - 1),
                     "ns/stage (reachability)": 1e9 * dt / (problem.N - 1),
                     **{f"{k} [ms]": 1e3 * v for k, v in sorted(phases.items())}})
        print({k: rows[-1][k] for k in ("case", "N", "status", "IP iterations", "minimal [ms]", "reachability [ms]",
                                        "ratio")}, flush=True)
    df = pd.DataFrame(rows).fillna(0.0)
    main_cols = ["case", "N", "status", "T [s]", "IP iterations", "minimal [ms]", "reachability [ms]", "ratio",
                 "ns/stage (minimal)", "ns/stage (reachability)"]
    phase_cols = [c for c in df.columns if c.endswith("[ms]") and c not in main_cols]
    fmt = lambda v: f"{v:.4g}" if isinstance(v, float) else str(v)  # noqa: E731
    e_min, e_reach = exponent(df, "minimal [ms]"), exponent(df, "reachability [ms]")
    ref = df[df.case == "reference"].iloc[0]
    at = {n: df[(df.case == "uniform") & (df.N == n)] for n in (527, 2000)}
    within = {n: (float(g.iloc[0]["ratio"]) if len(g) else float("nan")) for n, g in at.items()}
    body = "\n".join([
        f"Minimum of {args.repeat} warm solves (of {max(2, args.repeat // 2)} above N = 10,000) on problem.uncached() "
        "after one warm-up; the minimal loop: the minimum of its repeats. The machine is shared (2 cores, other "
        "jobs): the minimum is the least noisy statistic, the numbers still move by 10-30 %.", "",
        markdown_table(main_cols, [[fmt(r[c]) for c in main_cols] for _, r in df.iterrows()]), "",
        "Per phase (the fastest solve; nested: polish contains select_rows, interior_point, max_point_rows "
        "and lagrangian_bound):", "",
        markdown_table(["case", "N"] + phase_cols,
                       [[r["case"], r["N"]] + [fmt(r[c]) for c in phase_cols] for _, r in df.iterrows()]), "",
        f"Fitted exponent over N = {FIT[0]:,}-{FIT[1]:,} (uniform): reachability {e_reach:.3f} (target <= 1.1), "
        f"minimal loop {e_min:.3f}.",
        f"Reachability / minimal loop: {within[527]:.1f}x at N = 527, {within[2000]:.1f}x at N = 2,000 (target <= 20x); "
        f"reference case {ref['reachability [ms]']:.3f} ms (target <= 1 ms), {ref['ratio']:.1f}x its minimal loop."])
    write_results("reachability_scaling", "reachability against the minimal per-stage loop, N = 100-100,000", body, df,
                  script=Path(__file__).name, out=args.out)


if __name__ == "__main__":
    main()
