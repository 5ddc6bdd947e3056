"""toppra's computation time against N (issue 23 item 3): the toppra solver on the reference case
(full scenario: speed-dependent torque, full friction; toppra on its conservative approximation,
3 passes) under uniform discretisation at N = 100, 527, 1,000, 2,000, 5,000, 10,000 and 50,000,
split as the Solution reports it (build_time: our rows and toppra's setup; solve_time: toppra's
passes and the proof, whose share is extras['proof_time'] when the solver reaches it), with the
local exponents d log(time) / d log(N) between neighbouring N and one fitted over the whole range.
Min of REPEAT solves (by computation time; its split is reported) after a warm-up on a small
problem, the variants at one N taking turns in one process.

Variants (--variants):
  after   the solver as it is: RowConstraint hands toppra an F = I whose transpose is the scalar 1
          (toppra_._Identity), so toppra's seidel wrapper copies the rows;
  before  RowConstraint as it was: F = np.eye(R), so seidelWrapper.__init__ forms a.dot(F.T),
          b.dot(F.T) and c.dot(F.T) - g, three (N, R) x (R, R) products through OpenBLAS's dgemm,
          multithreaded past N R^2 of about 5.2e5 (N near 950 at R = 24).
Both give the same profile bit for bit (the T_before / T_after column).

    python benchmarks/bench_toppra_scaling.py [--out results/toppra_scaling] [--repeat 3]
        [--points 100 527 ...] [--variants after before] [--scenario reference|convex]

Writes results/toppra_scaling/toppra_scaling.md and .csv (naming the commit); run it from the
repository root. The machine's load changes the 'before' step (each multithreaded dgemm waits for
its worker threads): the timings are indicative."""

import argparse
import math
import os
import time
from contextlib import contextmanager
from pathlib import Path

import numpy as np
import pandas as pd
from toppra.constraint import DiscretizationType, canlinear_colloc_to_interpolate

from totp_bench.problem.profile import execution_time
from totp_bench.problem.scenario import Scenario, build
from totp_bench.reports.markdown import markdown_table
from totp_bench.solvers import make_solver
from totp_bench.solvers import toppra_
from _bench import write_results

POINTS = (100, 527, 1000, 2000, 5000, 10000, 50000)
SCENARIOS = {"reference": {}, "convex": dict(torque="constant", friction="coulomb")}
VARIANTS = ("after", "before")


def _params_before(self, path, gridpoints, *args, **kwargs):
    """RowConstraint.compute_constraint_params before issue 23: F = np.eye(R)."""
    R = self.a.shape[1]
    a, b, c, F, g = self.a, self.b, self.c, np.eye(R), np.zeros(R)
    if self.discretization_type == DiscretizationType.Interpolation:
        a, b, c, F, g, _, _ = canlinear_colloc_to_interpolate(a, b, c, F, g, None, None, gridpoints,
                                                              identical=True)
    return a, b, c, F, g, None, self.xbound


@contextmanager
def variant(name):
    """The solver as it is ('after'), or with the F = I of before ('before')."""
    kept = toppra_.RowConstraint.compute_constraint_params
    if name == "before":
        toppra_.RowConstraint.compute_constraint_params = _params_before
    try:
        yield
    finally:
        toppra_.RowConstraint.compute_constraint_params = kept


def best_of(solver, problem, repeat, variants):
    """{variant: the solution with the least computation time of `repeat` solves}, the variants
    taking turns (each repeat runs every variant once, in reversed order every other repeat) so that
    a change of load hits both."""
    sols = {v: [] for v in variants}
    for r in range(repeat):
        for v in (variants if r % 2 == 0 else variants[::-1]):
            with variant(v):
                sols[v].append(solver.solve(problem))
    return {v: min(s, key=lambda x: x.computation_time) for v, s in sols.items()}


def exponent(t0, t1, n0, n1):
    return math.log(t1 / t0) / math.log(n1 / n0) if t0 > 0 and t1 > 0 else float("nan")


def fitted_exponent(ns, ts):
    """Least-squares slope of log(time) on log(N)."""
    ok = [(n, t) for n, t in zip(ns, ts) if t > 0 and math.isfinite(t)]
    if len(ok) < 2:
        return float("nan")
    x, y = np.log([n for n, _ in ok]), np.log([t for _, t in ok])
    return float(np.polyfit(x, y, 1)[0])


def run(points, variants, repeat, scenario):
    solver = make_solver("toppra")
    solver.warm_up(build(Scenario(discretisation="uniform", points=100, **SCENARIOS[scenario])))
    rows = []
    for n in points:
        t0 = time.perf_counter()
        problem = build(Scenario(discretisation="uniform", points=n, **SCENARIOS[scenario]))
        print(f"N = {n}: problem built in {time.perf_counter() - t0:.1f} s", flush=True)
        for v, sol in best_of(solver, problem, repeat, variants).items():
            T = execution_time(sol.s, sol.sd) if sol.ok else float("nan")
            proof = sol.extras.get("proof_time", float("nan"))
            rows.append({"scenario": scenario, "variant": v, "N": problem.N, "status": sol.status, "T [s]": T,
                         "total [s]": sol.computation_time, "build [s]": sol.build_time,
                         "solve [s]": sol.solve_time, "proof [s]": proof,
                         "us per point": sol.computation_time / problem.N * 1e6, "sd": sol.sd})
            print(f"  {v:6s} {sol.status:9s} T = {T:.15f}  total {sol.computation_time * 1e3:9.2f} ms  build "
                  f"{sol.build_time * 1e3:8.2f}  solve {sol.solve_time * 1e3:9.2f}  proof {proof * 1e3:.2f}", flush=True)
    return pd.DataFrame(rows)


def with_exponents(df):
    """Local exponents of total, build and solve time against the previous N, per variant."""
    out = []
    for _, g in df.groupby("variant", sort=False):
        g = g.sort_values("N").copy()
        for col in ("total", "build", "solve"):
            t, n = g[f"{col} [s]"].to_numpy(), g["N"].to_numpy()
            g[f"exp {col}"] = [float("nan")] + [exponent(t[i - 1], t[i], n[i - 1], n[i]) for i in range(1, len(g))]
        out.append(g)
    return pd.concat(out)


def report(df, repeat, scenario):
    variants = list(dict.fromkeys(df.variant))
    ms = lambda v: f"{v * 1e3:.2f}" if math.isfinite(v) else "-"
    ex = lambda v: f"{v:.2f}" if math.isfinite(v) else "-"
    parts = [f"Scenario `{scenario}` (uniform discretisation), toppra solver with its default settings "
             f"(seidel, mvc-tangent, 3 passes). Min of {repeat} solves by computation time; build, solve and "
             f"proof are that solve's. Exponents: local, d log t / d log N from the previous N. "
             f"OPENBLAS_NUM_THREADS={os.environ.get('OPENBLAS_NUM_THREADS', 'unset')}, "
             f"{os.cpu_count()} CPUs (shared: timings are indicative).", ""]
    for v in variants:
        g = df[df.variant == v]
        cells = [(r["N"], r["status"], f"{r['T [s]']:.12f}", ms(r["total [s]"]), ms(r["build [s]"]),
                  ms(r["solve [s]"]), ms(r["proof [s]"]), f"{r['us per point']:.1f}", ex(r["exp total"]),
                  ex(r["exp build"]), ex(r["exp solve"])) for _, r in g.iterrows()]
        parts += [f"## {v}", "", markdown_table(
            ["N", "status", "T [s]", "total [ms]", "build [ms]", "solve [ms]", "proof [ms]", "us per point",
             "exp total", "exp build", "exp solve"], cells), "",
            f"Fitted exponent of total time over N = {g.N.min()}..{g.N.max()}: "
            f"{fitted_exponent(g.N, g['total [s]']):.2f}; over N >= 1000: "
            f"{fitted_exponent(g.N[g.N >= 1000], g['total [s]'][g.N >= 1000]):.2f}.", ""]
    if {"after", "before"} <= set(variants):
        cells = []
        for n, g in df.groupby("N"):
            a, b = g[g.variant == "after"].iloc[0], g[g.variant == "before"].iloc[0]
            same = a.status == b.status and a.sd is not None and b.sd is not None and np.array_equal(a.sd, b.sd)
            rel = b["T [s]"] / a["T [s]"] - 1 if math.isfinite(a["T [s]"]) else float("nan")
            cells.append((n, f"{b['total [s]'] / a['total [s]']:.2f}", f"{rel:.1e}", "yes" if same else "NO"))
        parts += ["## before / after", "", markdown_table(
            ["N", "time before / after", "T_before / T_after - 1", "same status and profile, bit for bit"], cells)]
    return "\n".join(parts)


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", default=None, help="write here instead of results/toppra_scaling")
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--points", type=int, nargs="+", default=list(POINTS))
    ap.add_argument("--variants", nargs="+", choices=VARIANTS, default=list(VARIANTS))
    ap.add_argument("--scenario", choices=tuple(SCENARIOS), default="reference")
    args = ap.parse_args()
    df = with_exponents(run(sorted(args.points), args.variants, args.repeat, args.scenario))
    body = report(df, args.repeat, args.scenario)
    write_results("toppra_scaling", "toppra's computation time against N", body, df.drop(columns="sd"),
                  script=Path(__file__).name, out=args.out)


if __name__ == "__main__":
    main()
