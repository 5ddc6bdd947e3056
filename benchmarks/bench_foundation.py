"""Foundation speed figures (issue 2): building the reference problem, accel_bounds throughput,
NI-like at N = 527. Run with `python benchmarks/bench_foundation.py [--out DIR]` (writes
results/foundation/foundation.md and foundation.csv, naming the commit; --out: another folder).

Targets: build (IK + coefficients, N about 500) < 1 s; accel_bounds >= 1e7 evaluations/s
(compiled caller, as the RL inner loop calls it); NI-like < 20 ms at N = 527."""

import argparse
import statistics
import time
from pathlib import Path

import numpy as np
import pandas as pd
from numba import njit

from totp_bench.model import load_robot
from totp_bench.problem.bounds import accel_bounds_arrays
from totp_bench.problem.scenario import Scenario, build, load_scenario_path
from totp_bench.reports.markdown import markdown_table
from totp_bench.solvers import make_solver
from _bench import write_results


@njit(cache=True)
def _sweep(ks, sds, args):
    m, c, f, g, qp, qpp, vmax, amax, lw, lT, ln = args
    acc = 0.0
    for i in range(ks.size):
        lo, hi = accel_bounds_arrays(ks[i], sds[i], m, c, f, g, qp, qpp, vmax, amax, lw, lT, ln)
        if lo <= hi:
            acc += hi - lo
    return acc


@njit(cache=True)
def _grid_sweep(N, M, delta, args):
    """Every state (k, i) of an N x M grid in order: the RL environment's access pattern."""
    m, c, f, g, qp, qpp, vmax, amax, lw, lT, ln = args
    acc = 0.0
    for k in range(N):
        for i in range(M + 1):
            lo, hi = accel_bounds_arrays(k, i * delta, m, c, f, g, qp, qpp, vmax, amax, lw, lT, ln)
            if lo <= hi:
                acc += hi - lo
    return acc


def median_time(fn, repeat):
    times = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return statistics.median(times)


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", default=None, help="write here instead of results/foundation")
    out = ap.parse_args().out
    build(Scenario())  # warm-up: numba compilation and caches are not part of the figure
    def fresh_build():
        robot = load_robot("gsk_rb03a1")
        return build(Scenario(), robot=robot, path=load_scenario_path(robot, None))
    t_build = median_time(fresh_build, 5)
    t_uniform = median_time(lambda: build(Scenario(discretisation="uniform", points=500)), 5)
    pr = build(Scenario())
    rng = np.random.default_rng(0)
    n_eval = 5_000_000
    ks = rng.integers(0, pr.N, n_eval)
    sds = rng.uniform(0, 1, n_eval) * pr.sd_velocity_limit[ks]
    args = pr.kernel_args[:11]   # the 11 arrays of accel_bounds_arrays (then the interpolation scheme's)
    _sweep(ks[:10], sds[:10], args)
    t_ab = median_time(lambda: _sweep(ks, sds, args), 3)
    delta = float(pr.sd_velocity_limit.max()) / 2000
    _grid_sweep(2, 10, delta, args)
    t_grid = median_time(lambda: _grid_sweep(pr.N, 2000, delta, args), 3)
    ni = make_solver("ni-like")
    pr.mvc  # noqa: B018  (compile)
    ni.solve(pr)
    def ni_cold():
        pr._mvc = None  # the MVC is part of NI-like's work
        ni.solve(pr)
    t_ni = median_time(ni_cold, 20)
    rows = [("build reference problem (selective 527: IK on 4000 candidates + coefficients)", f"{t_build * 1e3:.0f} ms", "< 1 s"),
            ("build uniform 500 points", f"{t_uniform * 1e3:.0f} ms", "< 1 s"),
            ("accel_bounds, compiled caller, random states", f"{n_eval / t_ab / 1e6:.1f} M evaluations/s", ">= 10 M/s"),
            ("accel_bounds, compiled caller, every state of the 527 x 2000 grid in order",
             f"{pr.N * 2001 / t_grid / 1e6:.1f} M evaluations/s", ">= 10 M/s"),
            ("NI-like at N = 527 (MVC + passes)", f"{t_ni * 1e3:.2f} ms", "< 20 ms")]
    body = "Median of 5 builds, 3 sweeps, 20 NI-like solves, after a warm-up (numba compilation not counted).\n\n" \
        + markdown_table(["what", "measured", "target"], rows) + "\n"
    write_results("foundation", "Foundation speed figures", body,
                  pd.DataFrame(rows, columns=["what", "measured", "target"]), script=Path(__file__).name, out=out)


if __name__ == "__main__":
    main()
