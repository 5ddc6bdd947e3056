"""`totp-bench benchmark SET` and `benchmark --list`: a test set (experiments/testset.py) run on the
sweep machinery (resumable, --jobs, --scheduler) and scored as qpbenchmark scores solvers
(experiments/scoring.py): results.csv, runs.csv (every scored run), summary.csv, report.md and the
performance profiles, in --out (default ./totp-bench-results/benchmark/SET)."""

import math
import sys
from pathlib import Path

from . import cli_checks
from .errors import TotpError, one_line
from .locations import default_results


def list_lines() -> tuple[list, int]:
    """One line per test set on the search path (name, instances, solvers, purpose); a set file that
    does not load is its error line. Returns (lines, how many did not load)."""
    from .experiments.testset import load_set, set_names
    lines, broken = [], 0
    for name in set_names():
        try:
            ts = load_set(name)
        except TotpError as exc:
            lines.append(f"{name}: cannot be loaded: {one_line(exc)}")
            broken += 1
            continue
        solvers = ", ".join(ts.solvers) if ts.solvers else "all solvers"
        lines.append(f"{ts.name}: {len(ts)} instances, time limit {ts.time_limit:g} s, {solvers} ({ts.source})")
        lines.append(f"    {ts.description}")
    return lines, broken


def _plan(args, ts):
    from .experiments.benchmark import BenchmarkPlan, check_overrides, choose_settings, choose_solvers
    from .experiments.compare import split_settings
    solvers = choose_solvers(args.solvers, ts)
    sets = cli_checks.set_keys(args.set)
    check_overrides(sets)
    per_solver, unused = split_settings(solvers, sets)
    if unused:
        raise TotpError(f"--set {unused[0]}=...: no listed solver has this setting ({', '.join(solvers)})")
    if args.certify is not None and not (math.isfinite(args.certify) and args.certify > 0):
        raise TotpError(f"--certify {args.certify}: the tolerance must be a positive percentage")
    cli_checks.check_rate(args.rate)
    execute = ()
    request = cli_checks.execution_request(args)
    if request is not None:
        execute = tuple(sorted({**request[0], "plants": request[1]}.items()))
    return BenchmarkPlan(ts, solvers, choose_settings(args.settings), tuple(per_solver.items()),
                         certify=args.certify, rate=float(args.rate), execute=execute)


def summary_lines(summary, settings) -> list:
    lines = []
    for st in settings:
        g = summary[summary["settings"] == st]
        lines.append(f"{st} settings: solver, success %, correct %, time (x best), gap (shm)")
        for r in g.itertuples():
            lines.append(f"  {r.solver:<13} {r.success_pct:5.0f} {r.correct_pct:5.0f} {r.time_slowdown:8.1f} "
                         f"{r.gap_shgeom:10.2e}")
    return lines


def cmd_benchmark(args):
    from .experiments.benchmark import validate_plan
    from .experiments.executors import make_executor
    from .experiments.sweep import run_sweep
    from .experiments.testset import load_set
    from .reports.benchmark_files import write_benchmark_files
    if args.list:
        if args.set_name is not None:
            raise TotpError(f"--list lists every set: drop {args.set_name!r}")
        lines, broken = list_lines()
        print("\n".join(lines) if lines else "no test sets on the search path")
        return 1 if broken else 0
    if args.set_name is None:
        raise TotpError("name a test set (totp-bench benchmark --list shows them)")
    cli_checks.check_sweep_args(args)
    cli_checks.check_sweep_options(args)
    if args.in_process and (args.jobs > 1 or args.scheduler):
        raise TotpError("--in-process runs one run at a time here: drop --jobs or --scheduler")
    ts = load_set(args.set_name)
    plan = _plan(args, ts)
    cli_checks.check_settings_files(plan.solvers)
    time_limit = float(args.timeout) if args.timeout is not None else ts.time_limit
    validate_plan(plan)
    out = Path(args.out) if args.out else default_results() / "benchmark" / ts.name
    jobs = plan.jobs()
    executor = make_executor(1, None, None) if args.in_process else make_executor(
        args.jobs, args.scheduler, time_limit, worker_wait=args.worker_wait)
    store = run_sweep(jobs, out, executor, time_limit, args.rerun, args.quiet,
                      meta={"command": "benchmark", "argv": sys.argv[1:], "set": ts.name, "time_limit": time_limit,
                            "solvers": list(plan.solvers), "settings": list(plan.settings)},
                      keep_failed=args.keep_failed, keep_arrays=False)
    written, _, _, summary = write_benchmark_files(plan, store, time_limit, args.figure_format)
    if not args.quiet:
        print("\n".join(summary_lines(summary, plan.settings)))
        print(f"benchmark {ts.name}: {len(ts)} instances x {len(plan.solvers)} solvers x {len(plan.settings)} "
              f"settings ({len(jobs)} runs with the references); {written[0]}")
    return 0
