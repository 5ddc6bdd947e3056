"""Does it run on the arm? (issue 21): every trajectory executed in closed loop on the robot as it
really is, and the price of headroom in T.

Cases: the reference case (gsk_rb03a1, stadium, 527 selective points), PUMA 560 and UR5 on their
default paths (200 uniform points). Trajectories (modes):
  - the collocation optimum (no certification),
  - certified collocation and certified interpolation (--certify 0.5 at 1 kHz),
  - headroom 5, 10 and 20 % (torque F, speed F/2), certified interpolation,
  - robust over the payload set (--model-set benchmarks/model_sets/<robot>_*.toml: payload -20 % and
    +20 % on the reference arm; +0.5 and +1 kg at the tool on PUMA and UR5), certified interpolation,
    alone and with 5 % headroom.
Solvers: reachability on every mode and case; on the reference case also nigm, iavrl-plus (prior)
and iavrl (prior) on 527 x 2000, uncertified (the grid learners' own plans: the collocation
optimum of their grid, headroom 10 %, robust), seed 0.
Each trajectory is executed (execution/, docs/execution.md: feedforward + PD at 15 Hz, RK4 with 8
sub-steps a period) on the nominal plant and on every plant of the robot's own plants.toml, at
1 and 4 kHz, with held and with interpolated setpoints.

Writes results/execute/execute.md, execute.csv (one row per trajectory x controller x plant) and
price.png (T against the worst path error over the payload set). Targets: executing the reference
trajectory at 1 kHz takes at most 0.5 s on one core; a mode whose worst path error over the
payload set is at most half that of the certified optimum.

Run: python benchmarks/bench_execute.py [--quick] [--out DIR]"""

import argparse
import time
from pathlib import Path

import numpy as np
import pandas as pd

from totp_bench.evaluation.run import run
from totp_bench.execution import ExecutionSettings, execute_solution
from totp_bench.model.plant_file import robot_model_set
from totp_bench.model.plants import plants
from totp_bench.problem.profile import execution_time
from totp_bench.problem.scenario import Scenario, build
from totp_bench.solvers import make_solver
from _bench import REPO, write_results

SETS = REPO / "benchmarks" / "model_sets"
CASES = {
    "reference": dict(robot="gsk_rb03a1", payload_set=SETS / "gsk_rb03a1_payload.toml", scenario={}),
    "PUMA 560": dict(robot="puma560", payload_set=SETS / "puma560_mass.toml",
                     scenario=dict(discretisation="uniform", points=200)),
    "UR5": dict(robot="ur5", payload_set=SETS / "ur5_mass.toml", scenario=dict(discretisation="uniform", points=200)),
}
# label: (scheme, certify [%], headroom (torque, speed), robust over the payload set)
MODES = {
    "collocation optimum": ("collocation", None, (0.0, 0.0), False),
    "certified collocation": ("collocation", 0.5, (0.0, 0.0), False),
    "certified interpolation": ("interpolation", 0.5, (0.0, 0.0), False),
    "headroom 5 %": ("interpolation", 0.5, (0.05, 0.025), False),
    "headroom 10 %": ("interpolation", 0.5, (0.10, 0.05), False),
    "headroom 20 %": ("interpolation", 0.5, (0.20, 0.10), False),
    "robust payload": ("interpolation", 0.5, (0.0, 0.0), True),
    "robust payload + headroom 5 %": ("interpolation", 0.5, (0.05, 0.025), True),
}
LEARNER_MODES = ("collocation optimum", "headroom 10 %", "robust payload")
LEARNERS = {"nigm": {"levels": 2000}, "iavrl-plus": {"levels": 2000, "prior": True},
            "iavrl": {"levels": 2000, "prior": True}}
CONTROLLERS = [(1000.0, "hold"), (1000.0, "interpolate"), (4000.0, "hold"), (4000.0, "interpolate")]
REFERENCE = "certified interpolation"   # the certified optimum the target compares with
HEADLINE_MM = 0.5


def plan(case, solver_name, mode, overrides):
    """(T, the solution, its problem, the plan's status) of one trajectory."""
    c = CASES[case]
    scheme, certify, headroom, robust = MODES[mode]
    if certify is not None and solver_name in LEARNERS:
        scheme, certify = "collocation", None     # the learners' own plans: uncertified (module docstring)
    sc = Scenario(robot=c["robot"], scheme=scheme, headroom=headroom,
                  model_set=str(c["payload_set"]) if robust else None, **c["scenario"])
    problem = build(sc)
    res = run(problem, make_solver(solver_name, overrides), certify=certify, rate=1000.0)
    sol = res.solution
    T = execution_time(sol.s, sol.sd) if sol.ok else float("nan")
    return T, sol, res.problem, sol.status, res.row.get("computation_time")


def execute_all(case, label, solver_name, sol, problem, plant_list, controllers):
    rows = []
    for rate, setpoints in controllers:
        st = ExecutionSettings(setpoints=setpoints)
        for name, plant in plant_list:
            t0 = time.perf_counter()
            ex = execute_solution(problem, sol, plant=plant, settings=st, rate=rate)
            m = ex.metrics
            rows.append({"case": case, "solver": solver_name, "mode": label, "rate_hz": rate, "setpoints": setpoints,
                         "plant": name, "T": m["T"], "path_error_max_mm": m["path_error_max_mm"],
                         "path_error_rms_mm": m["path_error_rms_mm"],
                         "orientation_error_max_deg": m["orientation_error_max_deg"],
                         "saturated_share": m["saturated_share"], "saturated_share_tick": m["saturated_share_tick"],
                         "worst_demand_pct": m["worst_demand_pct"], "overspeed_share": m["overspeed_share"],
                         "settling_time": m["settling_time"], "completion_time": m["completion_time"],
                         "execute_wall_s": time.perf_counter() - t0})
    return rows


def plant_list(robot):
    """(name, Robot) of the nominal plant, then every plant of the robot's own plants.toml."""
    out = [("nominal", robot)]
    own = robot_model_set(robot)
    if own is not None:
        out += [(spec.name, pr) for spec, pr in zip(own.plants, plants(robot, own))]
    return out


def payload_names(case):
    from totp_bench.model.plant_file import load_model_set
    from totp_bench.model.robot_file import load_robot
    return ["nominal"] + load_model_set(str(CASES[case]["payload_set"]), load_robot(CASES[case]["robot"])).names


def fresh_speed(problem, sol, repeat=5):
    """Seconds of one execution of the reference trajectory at 1 kHz (nominal plant): the best and the
    median of `repeat` warm calls, and the first call of this process (the kernels from numba's cache)."""
    times = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        execute_solution(problem, sol, settings=ExecutionSettings(), rate=1000.0)
        times.append(time.perf_counter() - t0)
    return min(times), float(np.median(times))


SWEEP_SOLVERS = "reachability,ni-like,nigm,toppra,socp,grid-dp"


def sweep_overhead():
    """Wall seconds of `totp-bench compare` of the fast solvers on the reference case (one job at a
    time, in this process) without and with --execute (the nominal plant and the robot's 4 plants)."""
    import tempfile
    from totp_bench.cli import main as cli
    out = {}
    for label, extra in (("without", []), ("with --execute", ["--execute"]),
                         ("with --execute --plants robot", ["--execute", "--plants", "robot"])):
        with tempfile.TemporaryDirectory() as tmp:
            t0 = time.perf_counter()
            rc = cli(["compare", "--solvers", SWEEP_SOLVERS, "--quiet", "--jobs", "1", "--out", tmp, *extra])
            out[label] = (time.perf_counter() - t0, rc)
    return out


def worst_over(df, names):
    """Per trajectory and controller: the worst path error over the plants `names`."""
    sub = df[df.plant.isin(names)]
    keys = ["case", "solver", "mode", "rate_hz", "setpoints"]
    g = sub.groupby(keys, sort=False)
    out = g.agg(T=("T", "first"), worst_mm=("path_error_max_mm", "max"),
                nominal_mm=("path_error_max_mm", "first"), saturated=("saturated_share", "max")).reset_index()
    return out


def price_figure(worst, out_png):
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    cases = list(dict.fromkeys(worst.case))
    fig, axes = plt.subplots(1, len(cases), figsize=(5.2 * len(cases), 4.4), squeeze=False)
    for ax, case in zip(axes[0], cases):
        w = worst[(worst.case == case) & (worst.solver == "reachability")]
        for (rate, sp), g in w.groupby(["rate_hz", "setpoints"], sort=False):
            g = g.sort_values("T")
            ax.plot(g["T"], g["worst_mm"], marker="o", label=f"{rate / 1000:g} kHz, {sp}")
        ax.axhline(HEADLINE_MM, color="0.5", lw=0.8, ls="--")
        ax.set_yscale("log")
        ax.set_xlabel("execution time T [s]")
        ax.set_ylabel("worst path error over the payload set [mm]")
        ax.set_title(f"{case}: reachability, every mode", fontsize=10)
        ax.legend(fontsize=8)
        ax.grid(alpha=0.3)
    fig.suptitle("The price of headroom: T against the worst path error (nominal and payload plants)", fontsize=11)
    fig.tight_layout()
    fig.savefig(out_png, dpi=110)
    plt.close(fig)


def markdown(df, worst, speed, plans, sweep):
    lines = []
    ref = worst[(worst.case == "reference")]
    # the headline: the cheapest T whose worst error over the payload set is within HEADLINE_MM
    ok = ref[ref.worst_mm <= HEADLINE_MM].sort_values("T")
    if len(ok):
        h = ok.iloc[0]
        lines.append(f"**Headline (reference case).** A path error of at most {HEADLINE_MM:g} mm on every model of the "
                     f"payload set (nominal, payload -20 %, +20 %) costs T = {h['T']:.4f} s: {h.solver}, "
                     f"{h['mode']}, {h.rate_hz / 1000:g} kHz, {h.setpoints} setpoints (worst {h.worst_mm:.3f} mm).")
    else:
        b = ref.sort_values("worst_mm").iloc[0]
        lines.append(f"**Headline (reference case).** No mode keeps the path error within {HEADLINE_MM:g} mm on every "
                     f"model of the payload set; the smallest worst-case error is {b.worst_mm:.3f} mm at "
                     f"T = {b['T']:.4f} s ({b.solver}, {b['mode']}, {b.rate_hz / 1000:g} kHz, {b.setpoints}).")
    base = ref[(ref.solver == "reachability") & (ref["mode"] == REFERENCE)]
    for (rate, sp), b in base.groupby(["rate_hz", "setpoints"], sort=False):
        b = b.iloc[0]
        cand = ref[(ref.rate_hz == rate) & (ref.setpoints == sp) & (ref.worst_mm <= 0.5 * b.worst_mm)].sort_values("T")
        hz = f"{rate / 1000:g} kHz, {sp}"
        if len(cand):
            c = cand.iloc[0]
            lines.append(f"- Target at {hz}: the certified optimum ({REFERENCE}, T = {b['T']:.4f} s) is {b.worst_mm:.3f} mm "
                         f"off in the worst case; {c.solver} {c['mode']} halves that ({c.worst_mm:.3f} mm) for "
                         f"T = {c['T']:.4f} s (+{(c['T'] / b['T'] - 1) * 100:.1f} %).")
        else:
            lines.append(f"- Target at {hz}: no mode reaches half of the certified optimum's {b.worst_mm:.3f} mm.")
    lines.append("")
    lines.append(f"Executing the reference trajectory (certified interpolation, 1 kHz, 8 sub-steps a period, nominal "
                 f"plant) takes {speed[0]:.3f} s (best of 5 warm calls; median {speed[1]:.3f} s) on one core; target "
                 "<= 0.5 s.")
    if sweep:
        (a, rca), (b, rcb), (c, rcc) = sweep.values()
        lines.append(f"`totp-bench compare --solvers {SWEEP_SOLVERS}` on the reference case (one job at a time, in one "
                     f"process): {a:.1f} s without execution, {b:.1f} s with `--execute` (the nominal plant): "
                     f"{b / a:.2f}x (target <= 2x); {c:.1f} s with `--execute --plants robot` (5 plants a job): "
                     f"{c / a:.2f}x (exit codes {rca}, {rcb}, {rcc}).")
    lines.append("")
    lines.append("## The plans")
    lines.append("")
    lines.append(pd.DataFrame(plans).to_markdown(index=False, floatfmt=".4f"))
    for case in dict.fromkeys(df.case):
        d = df[(df.case == case) & (df.rate_hz == 1000.0) & (df.setpoints == "hold")]
        piv = d.pivot_table(index=["solver", "mode"], columns="plant", values="path_error_max_mm", sort=False)
        sat = d[d.plant == "nominal"].set_index(["solver", "mode"])[["T", "saturated_share", "saturated_share_tick"]]
        tab = sat.join(piv)
        lines += ["", f"## {case}: path error [mm] per plant, 1 kHz, held setpoints (saturated share on the nominal plant: "
                  "ticks with a clip on some sub-step / at the tick)", "", tab.reset_index().to_markdown(index=False, floatfmt=".3f")]
        w = worst[worst.case == case].pivot_table(index=["solver", "mode"], columns=["rate_hz", "setpoints"],
                                                  values="worst_mm", sort=False)
        w.columns = [f"{r / 1000:g} kHz {sp}" for r, sp in w.columns]
        lines += ["", f"## {case}: worst path error over the payload set [mm], per controller", "",
                  w.reset_index().to_markdown(index=False, floatfmt=".3f")]
    lines += ["", "![price of headroom](price.png)"]
    return "\n".join(lines)


def main(argv=None):
    ap = argparse.ArgumentParser()
    ap.add_argument("--quick", action="store_true", help="the reference case, reachability, 1 kHz hold only")
    ap.add_argument("--out", default=None)
    args = ap.parse_args(argv)
    from totp_bench.model.robot_file import load_robot
    rows, plans = [], []
    speed = (float("nan"), float("nan"))
    cases = ["reference"] if args.quick else list(CASES)
    controllers = CONTROLLERS[:1] if args.quick else CONTROLLERS
    for case in cases:
        robot = load_robot(CASES[case]["robot"])
        plist = plant_list(robot)
        solvers = [("reachability", {})] + ([] if (args.quick or case != "reference") else list(LEARNERS.items()))
        for solver_name, ov in solvers:
            modes = MODES if solver_name == "reachability" else LEARNER_MODES
            for label in modes:
                t0 = time.perf_counter()
                T, sol, problem, status, comp = plan(case, solver_name, label, ov)
                plans.append({"case": case, "solver": solver_name, "mode": label, "status": status, "T [s]": T,
                              "points": problem.N, "computation [s]": comp,
                              "plan wall [s]": time.perf_counter() - t0})
                print(f"{case} {solver_name} {label}: {status} T = {T:.4f} s", flush=True)
                if not sol.ok:
                    continue
                if case == "reference" and solver_name == "reachability" and label == REFERENCE:
                    speed = fresh_speed(problem, sol)
                # plants are planned-robot variants; the problem's robot is the nominal one
                rows += execute_all(case, label, solver_name, sol, problem, plist, controllers)
    df = pd.DataFrame(rows)
    worst = pd.concat([worst_over(df[df.case == c], payload_names(c)) for c in cases], ignore_index=True)
    folder = Path(args.out) if args.out else REPO / "results" / "execute"
    folder.mkdir(parents=True, exist_ok=True)
    price_figure(worst, folder / "price.png")
    sweep = {} if args.quick else sweep_overhead()
    body = markdown(df, worst, speed, plans, sweep)
    write_results("execute", "Closed-loop execution and the price of headroom", body, df, out=args.out)


if __name__ == "__main__":
    main()
