"""Executability (issue 13): the constraint schemes and certified refinement, measured.

    python benchmarks/bench_certify.py [--out results/certify] [--quick]

Parts (each a table in certify.md; every run's row in certify.csv):
  A. the reference case (GSK-RB03A1-class arm, stadium, 527 selective points, speed-dependent
     torque, full friction), every solver, both schemes, --certify 0.5 at 1 kHz: certified?,
     rounds, final N, T before and after, the price of certification, the worst violation at
     1 kHz and re-checked at 5 kHz, the total computation time (solves + rebuilds + checks);
  B. either scheme alone, no refinement (reachability): the violation at 1 kHz and 5 kHz at
     N = 527 selective, 527 uniform and 2000 uniform;
  C. PUMA 560 and UR5 on their default paths and one blended polyline path file, certified at
     0.5 % by reachability and casadi;
  D. the one-joint closed form under interpolation (T against 2 sqrt(L I / tau));
  E. what ignoring the motor curve costs: reachability under each torque mode, with and without
     certification, checked against the true (speed-dependent) limits;
  F. reachability certified, total time (median of 7 warm runs), both schemes.
Grid learners under collocation get max_rounds 3 (their rounds are 30-60 s each and they do not
converge there, see docs/executability.md); --quick skips q-learning, iql and iavrl entirely."""

import argparse
import math
import statistics
import time
from pathlib import Path

import numpy as np
import pandas as pd

from totp_bench.atomic import write_frame, write_text
from totp_bench.evaluation.checker import check_profile, check_solution
from totp_bench.evaluation.run import run
from totp_bench.model import load_robot
from totp_bench.problem.profile import execution_time
from totp_bench.problem.scenario import Scenario, build, load_scenario_path
from totp_bench.reports.markdown import header, table
from totp_bench.solvers import make_solver
from _bench import REPO, code_commit

TOL = 0.5
SOLVERS = ("ni-like", "reachability", "toppra", "socp", "scp", "casadi", "nigm", "grid-dp", "iavrl-plus",
           "q-learning", "iql", "iavrl")
SLOW_LEARNERS = ("q-learning", "iql", "iavrl")
COMMIT = code_commit()   # every row says which code made it, "+dirty" if uncommitted (rows of parts not rerun are kept)
ONE_JOINT = REPO / "tests" / "data" / "one_joint"


TITLES = {"A": "A. Reference case, every solver, --certify 0.5 at 1 kHz",
              "B": "B. Either scheme alone, no refinement (reachability)",
              "C": "C. Other robots and paths, --certify 0.5 (reachability, casadi)",
              "D": "D. One-joint closed form (T = 2 sqrt(L I / tau))",
              "E": "E. Ignoring the motor curve: each torque mode checked against the true speed-dependent limits",
              "F": "F. reachability certified: total time (warm, median of 7)"}


def warm(name, problem):
    """One solve on a head of the problem: the timed runs exclude numba's one-off loading."""
    try:
        make_solver(name).solve(problem.head(12))
    except Exception:  # noqa: BLE001 - a warm-up only
        pass


def recheck(res, rate):
    sol, p = res.solution, res.problem
    if not sol.ok:
        return float("nan")
    return check_profile(p.robot, p.path, sol.s, sol.sd, p.torque, p.friction, rate=rate,
                         scheme=p.scheme).max_any_pct


def certified_row(res, part, label, **extra):
    r, c = res.row, res.certification
    T = r["execution_time"] if res.solution.ok else float("nan")
    T0 = c.execution_time_uncertified if c else float("nan")
    return {"part": part, "case": label, "solver": r["solver"], "scheme": r["scheme"], "status": r["status"],
            "certified": c.certified if c else "", "rounds": c.n_rounds if c else "", "points": r["initial_points"],
            "final points": r["final_points"], "T uncertified [s]": T0,
            "violation before [%]": c.rounds[0].get("max_pct", float("nan")) if (c and c.rounds) else float("nan"),
            "T [s]": T,
            "price [% of T]": 100 * (T / T0 - 1) if T == T and T0 == T0 else float("nan"),
            "max violation 1 kHz [%]": res.check.max_any_pct if res.check else float("nan"),
            "max violation 5 kHz [%]": recheck(res, 5000.0),
            "computation time [s]": r["computation_time"], "reason": r["reason"][:120], "commit": COMMIT, **extra}


def part_a(problem, solvers):
    rows = []
    for scheme in ("collocation", "interpolation"):
        p = problem.variant(scheme=scheme)
        for name in solvers:
            warm(name, p)
            rounds = 3 if (scheme == "collocation" and name in SLOW_LEARNERS) else 10
            res = run(p, make_solver(name), certify=TOL, max_rounds=rounds)
            rows.append(certified_row(res, "A", "reference", **{"max rounds": rounds}))
            print(rows[-1])
    df = pd.DataFrame(rows)
    best = df[(df.scheme == "collocation")]["T uncertified [s]"].min()
    df["T / best collocation T - 1 [%]"] = 100 * (df["T [s]"] / best - 1)
    return df


def part_b(robot, path):
    rows = []
    for disc, n in (("selective", 527), ("uniform", 527), ("uniform", 2000)):
        base = build(Scenario(discretisation=disc, points=n), robot=robot, path=path)
        for scheme in ("collocation", "interpolation"):
            p = base.variant(scheme=scheme)
            sol = make_solver("reachability").solve(p)
            r1 = check_solution(p, sol)
            r5 = check_solution(p, sol, rate=5000.0)
            rows.append({"part": "B", "commit": COMMIT, "discretisation": f"{n} {disc}", "scheme": scheme,
                         "T [s]": execution_time(sol.s, sol.sd), "at grid points [%]": r1.max_grid_violation_pct,
                         "max violation 1 kHz [%]": r1.max_any_pct, "max violation 5 kHz [%]": r5.max_any_pct,
                         "worst": f"joint {r1.worst['joint']} {r1.worst['what']}, t = {r1.worst['t']:.4f} s"})
            print(rows[-1])
    return pd.DataFrame(rows)


def part_c():
    cases = [("puma560", None), ("ur5", None), ("puma560", "puma560_tight_blends"),
             ("gsk_rb03a1", "gsk_rb03a1_polyline")]
    rows = []
    for robot, path in cases:
        base = build(Scenario(robot=robot, path=path))
        for scheme in ("collocation", "interpolation"):
            p = base.variant(scheme=scheme)
            for name in ("reachability", "casadi"):
                warm(name, p)
                res = run(p, make_solver(name), certify=TOL)
                rows.append(certified_row(res, "C", f"{robot} / {Path(path).stem if path else 'default path'}"))
                print(rows[-1])
    return pd.DataFrame(rows)


def part_d():
    p = build(Scenario(robot=str(ONE_JOINT), torque="constant", friction="none", discretisation="uniform", points=500))
    exact = 2.0 * math.sqrt(2.0 * 0.5 / 10.0)
    rows = []
    for scheme in ("collocation", "interpolation"):
        for name in ("reachability", "ni-like", "toppra", "socp", "casadi"):
            sol = make_solver(name).solve(p.variant(scheme=scheme))
            T = execution_time(sol.s, sol.sd)
            rows.append({"part": "D", "commit": COMMIT, "scheme": scheme, "solver": name, "T [s]": T, "analytic [s]": exact,
                         "relative error": T / exact - 1})
    return pd.DataFrame(rows)


def part_e(problem):
    rows = []
    for torque in ("constant", "speed-dependent", "continuous"):
        for scheme, certify in (("collocation", None), ("collocation", TOL), ("interpolation", TOL)):
            p = problem.variant(torque=torque, scheme=scheme)
            res = run(p, make_solver("reachability"), certify=certify)
            sol, q = res.solution, res.problem
            true = check_profile(q.robot, q.path, sol.s, sol.sd, "speed-dependent", q.friction, scheme=scheme)
            rows.append({"part": "E", "commit": COMMIT, "torque mode solved": torque, "scheme": scheme,
                         "certified (own limits)": "no refinement" if certify is None else res.row["certified"],
                         "points": q.N, "T [s]": res.row["execution_time"],
                         "true limits, at grid points [%]": true.max_grid_violation_pct,
                         "true limits, anywhere at 1 kHz [%]": true.max_any_pct})
            print(rows[-1])
    df = pd.DataFrame(rows)
    ref = df[(df["torque mode solved"] == "speed-dependent") & (df["certified (own limits)"] == "no refinement")]["T [s]"].iloc[0]
    df["T vs speed-dependent collocation [%]"] = 100 * (df["T [s]"] / ref - 1)
    return df


def part_f(problem, repeat=7):
    rows = []
    for scheme in ("collocation", "interpolation"):
        p = problem.variant(scheme=scheme)
        warm("reachability", p)
        run(p, make_solver("reachability"), certify=TOL)
        times, res = [], None
        for _ in range(repeat):
            t0 = time.perf_counter()
            res = run(p, make_solver("reachability"), certify=TOL)
            times.append(time.perf_counter() - t0)
        c = res.certification
        rows.append({"part": "F", "commit": COMMIT, "scheme": scheme, "rounds": c.n_rounds, "final points": res.problem.N,
                     "total [ms] (median)": 1000 * statistics.median(times), "min [ms]": 1000 * min(times),
                     "solves [ms]": 1000 * sum(r["wall_solve"] for r in c.rounds),
                     "checks [ms]": 1000 * sum(r.get("check_time", 0.0) for r in c.rounds),
                     "rebuilds [ms]": 1000 * sum(r.get("rebuild_time", 0.0) for r in c.rounds),
                     "collocation solve alone [ms]": 1000 * _solve_time(problem)})
        print(rows[-1])
    return pd.DataFrame(rows)


def _solve_time(problem):
    s = make_solver("reachability")
    s.solve(problem)
    t0 = time.perf_counter()
    for _ in range(10):
        s.solve(problem)
    return (time.perf_counter() - t0) / 10


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--out", default="results/certify")
    ap.add_argument("--quick", action="store_true", help="skip the slow learners (q-learning, iql, iavrl)")
    ap.add_argument("--parts", default="ABCDEF")
    ap.add_argument("--solvers", default=None, help="part A: only these solvers (comma-separated); their rows are replaced")
    args = ap.parse_args()
    robot = load_robot("gsk_rb03a1")
    path = load_scenario_path(robot, None)
    problem = build(Scenario(), robot=robot, path=path)
    solvers = [s for s in SOLVERS if not (args.quick and s in SLOW_LEARNERS)]
    only = args.solvers.split(",") if args.solvers else None
    if only:
        solvers = [s for s in solvers if s in only]
    fns = {"A": lambda: part_a(problem, solvers), "B": lambda: part_b(robot, path), "C": part_c, "D": part_d,
           "E": lambda: part_e(problem), "F": lambda: part_f(problem)}
    out = Path(args.out)
    old = pd.read_csv(out / "certify.csv") if (out / "certify.csv").is_file() else pd.DataFrame({"part": []})
    rerun = old.part.isin(list(args.parts))
    if only and "solver" in old:   # part A for some solvers: the other rows stay
        rerun &= ~((old.part == "A") & ~old.solver.isin(only))
    frames = [old[~rerun]]   # the rows not rerun are kept as they were
    for key in args.parts:
        t0 = time.perf_counter()
        df = fns[key]()
        df["part seconds"] = round(time.perf_counter() - t0, 1)
        if only and key == "A" and "part seconds" in frames[0]:
            df["part seconds"] = frames[0].loc[frames[0].part == "A", "part seconds"].max()
        frames.append(df)
        frame = pd.concat(frames, ignore_index=True)
        write_frame(out / "certify.csv", frame)
        write_text(out / "certify.md", render(frame, TITLES))
    print(render(pd.concat(frames, ignore_index=True), TITLES))


def render(frame, titles=None):
    parts = [header("Executability: constraint schemes and certified refinement")]
    for key in sorted(set(frame.part)):
        df = frame[frame.part == key].dropna(axis=1, how="all")
        if key == "A":   # solver order, collocation first (rows rerun for some solvers come last)
            df = df.assign(_o=[(sc != "collocation", SOLVERS.index(s)) for sc, s in zip(df.scheme, df.solver)])
            df = df.sort_values("_o").drop(columns="_o")
        for col in df.columns:   # counts read back from the csv as floats
            v = df[col]
            if v.dtype.kind == "f" and v.notna().any() and np.all(v.dropna() == np.round(v.dropna())) \
                    and col in ("rounds", "points", "final points", "max rounds"):
                df[col] = v.astype("Int64")
        secs = df.pop("part seconds").iloc[0] if "part seconds" in df else float("nan")
        took = f"({secs:.0f} s)\n\n" if secs == secs else ""
        parts.append(f"## {(titles or TITLES)[key]}\n\n{took}{table(df.drop(columns=['part']).reset_index(drop=True))}\n")
    return "\n".join(parts)


if __name__ == "__main__":
    np.seterr(all="ignore")
    main()
