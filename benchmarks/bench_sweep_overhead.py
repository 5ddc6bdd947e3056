"""What a sweep costs beyond its runs, --jobs 1 against --jobs 2 (issue 23, item 4).

For the six fast solvers (ni-like, nigm, reachability, toppra, socp, scp) and for --solvers all,
on the reference case (527 selective points, speed-dependent torque, full friction, grid solvers at
M = 2000): `totp-bench compare --solvers S --jobs J --quiet --out NEW_FOLDER` for J = 1 and 2, each
in a fresh Python process (what a user's command pays: the interpreter, the imports, the pool's
start), calling totp_bench.cli.main in that process with timers around its parts:

- command: cli.main, from the parsed arguments to the figures written, with the imports cmd_compare
  makes (made here before cli.main, to wrap their functions with timers);
- process: the whole child process (interpreter start and imports too), seen from here; CPU: the
  user + system seconds of that process and the processes it waited for (its pool's workers when
  forked off it; not those a forkserver started, as in code before issue 23: there CPU is too low);
- sweep: experiments.sweep.run_sweep (the runs and the rows written); validate: validate_jobs (the
  problems built in the parent); figures: report.md and the figures;
- per job: its wall time in the process that ran it (a pool worker, or the sweep's own process
  with --jobs 1), from receiving the job to its result (the executors' `timings`), minus its
  computation_time and load_time from results.csv: its overhead (the check at 1 kHz, the row, the
  problem when it is not handed over). "wall seen from the sweep" adds the hand-over of the
  problem and the pipe. Code without the executors' timings (before issue 23): the wall time of
  each run_isolated / run_job call seen from the sweep (a child's start and problem build included).

Targets: every job's overhead <= 0.3 s; the sweep with --jobs 2 never slower than with --jobs 1;
`compare --solvers all --jobs 2` at most 1.2x its longest job.

The machine this runs on may be shared (2 cores, other jobs): timings are noisy, so every
configuration runs REPEAT times (--jobs 1 and 2 alternating) and the table gives the minimum over
the repeats of each figure (each job's overhead: its minimum over the repeats; the ratios: the
minimum over the repeats of each repeat's own ratio).

Run: python benchmarks/bench_sweep_overhead.py [--repeat R] [--cases fast,all] [--out DIR]
(default out: results/sweep_overhead; numba's disk cache should be warm: run any sweep once before)"""

import argparse
import json
import resource
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from _bench import time_calls   # stdlib only: nothing heavy before the child measures its imports

HERE = Path(__file__).resolve().parent
FAST = "ni-like,nigm,reachability,toppra,socp,scp"
CASES = {"fast": FAST, "all": "all"}
REPEAT = 3
OVERHEAD_TARGET = 0.3     # s a job may cost beyond its computation and load time
ALL_RATIO_TARGET = 1.2    # compare --solvers all --jobs 2 against its longest job


def child(jobs: int, solvers: str, out: str) -> dict:
    """In the fresh process: the compare command with timers; a dict (printed as JSON)."""
    t_process = time.perf_counter()
    import totp_bench.cli as cli
    t_command = time.perf_counter()   # the command: what cmd_compare imports and does (its imports are done here)
    from totp_bench.experiments import executors, sweep, validate
    from totp_bench.reports import sweep_files
    import pandas as pd
    imported = time.perf_counter() - t_process
    spent, made = {}, []

    time_calls(sweep, "run_sweep", spent, "sweep")
    time_calls(validate, "validate_jobs", spent, "validate")
    time_calls(sweep_files, "write_sweep_files", spent, "figures")
    real_make = executors.make_executor

    def make(*a, **k):
        ex = real_make(*a, **k)
        made.append(ex)
        return ex
    executors.make_executor = make
    seen = []      # code without the executors' timings (before issue 23): each job's wall seen from the sweep

    def job_timer(name):
        real = getattr(executors, name)

        def wrapper(job, *a, **k):
            t0 = time.perf_counter()
            res = real(job, *a, **k)
            took = time.perf_counter() - t0
            seen.append({"key": job.key(), "solver": job.solver, "worker": None, "job_seconds": took,
                         "wall_seconds": took})
            return res
        setattr(executors, name, wrapper)
    for name in ("run_isolated", "run_job"):
        if hasattr(executors, name):
            job_timer(name)
    rc = cli.main(["compare", "--solvers", solvers, "--jobs", str(jobs), "--quiet", "--out", out])
    command = time.perf_counter() - t_command
    df = pd.read_csv(Path(out) / "results.csv", keep_default_na=False).set_index("key")
    timings = getattr(made[0], "timings", None) if made else None
    if timings is None:
        timings = seen
    rows = []
    for t in timings or []:
        r = df.loc[t["key"]]
        comp = float(r.computation_time)
        load = float(r.load_time) if r.load_time != "" else 0.0
        rows.append({"solver": t["solver"], "status": r.status, "worker": t["worker"], "forked": t.get("forked"),
                     "handed_problem": t.get("handed_problem"), "job": t["job_seconds"],
                     "wall": t["wall_seconds"], "wait": t.get("wait_seconds", 0.0),
                     "computation_time": comp, "load_time": load,
                     "overhead": None if t["job_seconds"] is None else t["job_seconds"] - comp - load})
    return {"rc": rc, "imports": imported, "command": command, **spent, "executor": made[0].name if made else "",
            "jobs": rows}


def measure(jobs: int, solvers: str) -> dict:
    with tempfile.TemporaryDirectory(prefix="sweep_overhead_") as tmp:
        before = resource.getrusage(resource.RUSAGE_CHILDREN)
        t0 = time.perf_counter()
        out = subprocess.run([sys.executable, __file__, "--child", str(jobs), solvers, str(Path(tmp) / "out")],
                             capture_output=True, text=True, cwd=HERE)
        wall = time.perf_counter() - t0
        after = resource.getrusage(resource.RUSAGE_CHILDREN)
    if out.returncode != 0:
        raise SystemExit(f"--jobs {jobs} --solvers {solvers}: the child failed:\n{out.stderr[-3000:]}")
    res = json.loads(out.stdout.strip().splitlines()[-1])
    if res["rc"] != 0:
        raise SystemExit(f"--jobs {jobs} --solvers {solvers}: compare exited {res['rc']}:\n{out.stderr[-3000:]}")
    res["process"] = wall
    res["cpu"] = (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)
    return res


def _fmt(v, digits=3):
    return "" if v is None else f"{v:.{digits}f}"


def main(argv=None):
    import pandas as pd
    from _bench import write_results
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--repeat", type=int, default=REPEAT)
    ap.add_argument("--cases", default="fast,all", help="comma-separated: fast, all")
    ap.add_argument("--out", default=None, help="output folder (default results/sweep_overhead)")
    args = ap.parse_args(argv)
    cases = [c.strip() for c in args.cases.split(",") if c.strip()]
    runs = []          # one dict per (case, jobs, repeat)
    for case in cases:
        for rep in range(args.repeat):
            for jobs in (1, 2):
                r = measure(jobs, CASES[case])
                longest = max((j["job"] for j in r["jobs"] if j["job"] is not None), default=float("nan"))
                runs.append({"case": case, "jobs": jobs, "repeat": rep, **{k: r.get(k) for k in
                             ("process", "cpu", "command", "imports", "validate", "sweep", "figures")},
                             "longest_job": longest, "job_rows": r["jobs"]})
                worst = max((j["overhead"] for j in r["jobs"] if j["overhead"] is not None), default=float("nan"))
                print(f"{case:4s} --jobs {jobs} #{rep}: process {r['process']:.2f} s (CPU {r['cpu']:.2f} s), "
                      f"command {r['command']:.2f} s, "
                      f"sweep {r['sweep']:.2f} s, figures {r.get('figures', 0):.2f} s, longest job {longest:.2f} s, "
                      f"worst job overhead {worst:.3f} s", flush=True)

    # the sweep-level table: minimum over the repeats
    frame = pd.DataFrame([{k: v for k, v in r.items() if k != "job_rows"} for r in runs])
    frame["sweep / longest job"] = frame["sweep"] / frame["longest_job"]
    frame["command / longest job"] = frame["command"] / frame["longest_job"]
    summary = frame.groupby(["case", "jobs"], sort=False).min(numeric_only=True).drop(columns="repeat")
    lines = ["## Sweeps (seconds; each the minimum over the repeats)", "",
             "| case | --jobs | process | CPU | command | sweep | validate | figures | longest job | "
             "sweep / longest job | command / longest job |", "|---|---|---|---|---|---|---|---|---|---|---|"]
    for (case, jobs), s in summary.iterrows():
        lines.append(f"| {case} | {jobs} | {s.process:.2f} | {s.cpu:.2f} | {s.command:.2f} | {s.sweep:.2f} | "
                     f"{s.validate:.2f} | "
                     f"{s.figures:.2f} | {s.longest_job:.2f} | {s['sweep / longest job']:.2f} | "
                     f"{s['command / longest job']:.2f} |")

    # the per-job table: each job's overhead, its minimum over the repeats
    jobs_frame = pd.DataFrame([{"case": r["case"], "jobs": r["jobs"], "repeat": r["repeat"], **j}
                               for r in runs for j in r["job_rows"]])
    per_job = jobs_frame.groupby(["case", "jobs", "solver"], sort=False).agg(
        status=("status", "first"), job=("job", "min"), wall=("wall", "min"),
        computation_time=("computation_time", "min"),
        load_time=("load_time", "min"), overhead=("overhead", "min"), overhead_max=("overhead", "max"))
    lines += ["", "## Jobs (seconds; each the minimum over the repeats, overhead also its maximum)", "",
              "| case | --jobs | solver | status | wall in its process | wall seen from the sweep | computation_time | "
              "load_time | overhead (min) | overhead (max) |", "|---|---|---|---|---|---|---|---|---|---|"]
    for (case, jobs, solver), j in per_job.iterrows():
        lines.append(f"| {case} | {jobs} | {solver} | {j.status} | {_fmt(j.job)} | {_fmt(j.wall)} | "
                     f"{_fmt(j.computation_time)} | {_fmt(j.load_time)} | {_fmt(j.overhead)} | "
                     f"{_fmt(j.overhead_max)} |")

    # the targets
    verdicts = []
    worst = per_job.overhead.max()
    verdicts.append(f"- every job's overhead <= {OVERHEAD_TARGET} s: worst {worst:.3f} s (of the per-job minima; the "
                    f"worst single measurement {per_job.overhead_max.max():.3f} s): "
                    f"{'met' if worst <= OVERHEAD_TARGET else 'NOT met'}")
    for case in cases:
        if (case, 1) in summary.index and (case, 2) in summary.index:
            one, two = summary.loc[(case, 1)], summary.loc[(case, 2)]
            verdicts.append(f"- {case}: --jobs 2 sweep {two.sweep:.2f} s against --jobs 1 {one.sweep:.2f} s "
                            f"({'not slower' if two.sweep <= one.sweep else 'SLOWER'}); command {two.command:.2f} s "
                            f"against {one.command:.2f} s "
                            f"({'not slower' if two.command <= one.command else 'SLOWER'}); "
                            f"process {two.process:.2f} s against {one.process:.2f} s")
    if ("all", 2) in summary.index:
        s = summary.loc[("all", 2)]
        r_sweep, r_cmd = s["sweep / longest job"], s["command / longest job"]
        verdicts.append(f"- all, --jobs 2: the sweep {r_sweep:.2f}x its longest job, the whole command {r_cmd:.2f}x "
                        f"(target <= {ALL_RATIO_TARGET}x): sweep "
                        f"{'met' if r_sweep <= ALL_RATIO_TARGET else 'NOT met'}, "
                        f"command {'met' if r_cmd <= ALL_RATIO_TARGET else 'NOT met'}")
    body = "\n".join([
        "Each configuration: `totp-bench compare --solvers S --jobs J --quiet` into a new folder, in a fresh "
        "process calling `totp_bench.cli.main` with timers (module docstring). "
        f"{args.repeat} repeats, --jobs 1 and 2 alternating; the machine is shared (2 cores, other jobs running), "
        "so every figure is the minimum over the repeats. A job's overhead: its wall time in the process that ran "
        "it minus its computation_time and load_time (results.csv). The longest job: the largest wall time of a "
        "job in its process, in the same repeat.", "", "## Targets", "", *verdicts, "", *lines])
    jobs_frame = jobs_frame.assign(overhead_target=OVERHEAD_TARGET)
    write_results("sweep_overhead", "Sweep overhead, --jobs 1 against --jobs 2", body, frame=jobs_frame,
                  out=args.out)


if __name__ == "__main__":
    if len(sys.argv) > 1 and sys.argv[1] == "--child":
        print(json.dumps(child(int(sys.argv[2]), sys.argv[3], sys.argv[4])))
    else:
        main()
