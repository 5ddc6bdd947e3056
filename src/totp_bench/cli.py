"""Command line: `totp-bench run`, `compare`, `reproduce`, `benchmark`, `check`, `execute`, `plot`,
`solvers`, `settings`, `robots`, `paths`, `check-robot`, `pose`.

Every TotpError (bad robot file, unreachable path, unknown solver, bad setting) is printed as one
clear line on stderr and the command exits with status 2, without a traceback."""

import argparse
import dataclasses
import re
import sys
import warnings
from pathlib import Path

from . import cli_checks, cli_robot
from .errors import TotpError, one_line
from .locations import RESULTS, default_results
from .model.robot import FRICTION_MODES, TORQUE_MODES
from .problem.scheme import SCHEMES, scheme_problem
from .reports.export import EXPORT_FORMATS

FIGURE_FORMATS = ("png", "pdf", "svg")   # reports/figures.FIGURE_FORMATS (not imported: matplotlib is slow to load)

EXIT_USAGE = 2


def _parse_sets(items):
    return cli_checks.set_keys(items)   # key=value pairs, each key once


def _parse_grid(text):
    m = re.fullmatch(r"\s*(\d+)\s*[xX]\s*(\d+)\s*", text or "")
    if not m:
        raise TotpError(f"--grid {text!r}: expected NxM, for example 527x2000")
    return int(m.group(1)), int(m.group(2))


def add_scenario_args(p):
    p.add_argument("--robot", default="gsk_rb03a1", help="robot name (totp-bench robots) or a robot folder")
    p.add_argument("--path", default=None, help="path name (totp-bench paths) or file (default: the robot's default path)")
    p.add_argument("--torque", choices=TORQUE_MODES, default="speed-dependent")
    p.add_argument("--friction", choices=FRICTION_MODES, default="full")
    p.add_argument("--points", type=int, default=None,
                   help="N points: uniform, or the selective target with --selective (default: selective, 527)")
    p.add_argument("--selective", action="store_true", help="selective discretisation (paper 4.11)")
    p.add_argument("--unscaled", action="store_true",
                   help="with --selective: the paper's raw thresholds, no target N")
    p.add_argument("--grid", default=None, help="NxM: N points (selective target) and M sd levels")
    p.add_argument("--levels", type=int, default=None, help="M, sd levels of the phase-plane grid")


def add_executability_args(p, sweep=False):
    p.add_argument("--scheme", default="collocation",
                   help=("constraint scheme(s), comma-separated: " if sweep else "constraint scheme: ")
                   + "collocation (the paper's: limits at each segment's start) or interpolation "
                   "(at both ends of every segment)")
    p.add_argument("--certify", type=float, default=None, metavar="TOL",
                   help="certified refinement: split violating segments until the check at --rate "
                        "finds no violation above TOL percent of any limit")
    p.add_argument("--rate", type=float, default=1000.0, help="controller rate of the check [Hz] (default 1000)")
    p.add_argument("--max-rounds", type=int, default=10, help="with --certify: solves at most (default 10)")


def add_planning_args(p):
    p.add_argument("--headroom", default=None, metavar="torque=F,speed=F",
                   help="plan on limits lowered by these fractions (e.g. torque=0.1,speed=0.05); the check and the "
                        "certification hold the true limits")
    p.add_argument("--model-set", default=None, metavar="SET",
                   help="plan so that the limits hold on every plant of this model set too: a file, a name, or "
                        "robot (the robot's own plants.toml); the check and --certify then cover every model")


def add_execution_args(p, command):
    """The execution options: of `execute` (command "execute"), or of --execute on run and compare."""
    if command != "execute":
        p.add_argument("--execute", action="store_true",
                       help="after the solve (and certification) execute the trajectory at the check rate in "
                            "closed loop on the planning robot (docs/execution.md)"
                            + (": execution.csv, execution.json and figures in the output folder"
                               if command == "run" else ": execution columns in results.csv"))
    p.add_argument("--plants", default=None, metavar="SET",
                   help="execute on every plant of this model set too: a file, a name, or robot (the robot's own "
                        "plants.toml)")
    p.add_argument("--mode", default=None, metavar="pd|computed-torque",
                   help="the controller: pd (default: feedforward + decentralised PD) or computed-torque")
    p.add_argument("--bandwidth", type=float, default=None, metavar="HZ",
                   help="position-loop bandwidth [Hz] (default 15; 0 = feedforward only)")
    p.add_argument("--setpoints", default=None, metavar="hold|interpolate",
                   help="hold (default: zero-order hold of each tick's command) or interpolate (the drive "
                        "interpolates the setpoints)")
    p.add_argument("--substeps", type=int, default=None, metavar="K",
                   help="RK4 sub-steps per control period (default 8)")
    p.add_argument("--torque-rate", type=float, default=None, metavar="R",
                   help="current-loop slew limit in peak torques per second (default: none, an ideal current loop)")


def executability_from_args(args):
    """(schemes, certify, rate, max_rounds) validated."""
    import math
    schemes = _csv_list(args.scheme)
    if not schemes:
        raise TotpError(f"--scheme: give {' or '.join(SCHEMES)}")
    for sc in schemes:
        bad = scheme_problem(sc, "--scheme")
        if bad:
            raise TotpError(bad)
    if args.certify is not None and not (math.isfinite(args.certify) and args.certify > 0):
        raise TotpError(f"--certify {args.certify}: the tolerance must be a positive percentage")
    cli_checks.check_rate(args.rate)
    if args.max_rounds < 1:
        raise TotpError(f"--max-rounds {args.max_rounds}: must be at least 1")
    return schemes, args.certify, float(args.rate), int(args.max_rounds)


def scenario_from_args(args):
    from .problem.scenario import Scenario
    points, selective = args.points, args.selective
    if args.grid:
        points, levels = _parse_grid(args.grid)
        if args.levels is not None and args.levels != levels:
            raise TotpError(f"--grid {args.grid} and --levels {args.levels} disagree")
        args.levels = levels
        selective = selective or args.points is None
    disc = "uniform" if (points is not None and not selective) else "selective"
    return Scenario(robot=args.robot, path=args.path, torque=args.torque, friction=args.friction,
                    discretisation=disc, points=points, unscaled=args.unscaled,
                    scheme=getattr(args, "scheme", "collocation"), headroom=cli_checks.headroom(args),
                    model_set=model_set_from_args(args))


def model_set_from_args(args):
    """--model-set as the Scenario takes it ("robot": the robot's own plants.toml, by path; a file
    given by a relative path made absolute, so that a sweep's worker in another folder finds it; a
    name as given, found on the search path)."""
    if getattr(args, "model_set", None) is None:
        return None
    from .execution.on_plants import OWN_SET, model_set_path
    if args.model_set != OWN_SET:
        given = Path(args.model_set).expanduser()
        return str(given.resolve()) if given.is_file() else args.model_set
    from .model.robot_file import load_robot
    return model_set_path(load_robot(args.robot), args.model_set)


def solver_overrides(args, name):
    from .solvers import solver_class
    fields = {f.name for f in dataclasses.fields(solver_class(name).Settings)}
    ov = {}
    if getattr(args, "levels", None) is not None:
        if "levels" not in fields:
            raise TotpError(f"--levels/--grid: solver {name} does not work on a grid")
        ov["levels"] = args.levels
    if getattr(args, "seed", None) is not None:
        ov["seed"] = args.seed
    if getattr(args, "prior", None) is not None:
        if "prior" not in fields:
            raise TotpError(f"--prior: solver {name} has no prior-knowledge setting")
        ov["prior"] = args.prior
    ov.update(_parse_sets(getattr(args, "set", None)))
    return ov


def cmd_run(args):
    """`run`: the options checked, then api.solve and Result.save (the CLI is a layer over the API)."""
    from . import api
    from .reports.run_files import check_run_folder, new_run_folder
    schemes, certify, rate, max_rounds = executability_from_args(args)
    if len(schemes) != 1:
        raise TotpError(f"--scheme {args.scheme!r}: run takes one scheme (compare takes a list)")
    args.scheme = schemes[0]
    if certify is not None and args.no_check:
        raise TotpError("--certify needs the check: drop --no-check")
    cli_checks.check_run_options(args)
    if args.export_rate is not None:
        cli_checks.check_rate(args.export_rate, "--export-rate")
    request = cli_checks.execution_request(args)
    cli_checks.check_settings_files([args.solver])
    scenario = scenario_from_args(args)
    overrides = solver_overrides(args, args.solver)
    if args.out:
        out = Path(args.out)
        check_run_folder(out, args.overwrite)       # before the solve: a refusal costs nothing
    else:
        base = default_results() / "runs" / args.solver
        out = base if args.overwrite else new_run_folder(base)
    robot = api.robot_of(scenario.robot)
    if request is not None:   # the plant set and the settings checked before the solve
        from .execution import ExecutionSettings, plant_set
        plants = plant_set(robot, request[1])
        exec_settings = ExecutionSettings(**request[0])
    from .reports.progress import RunProgress, loading_line
    progress = None if args.no_progress else RunProgress(args.solver, sys.stderr)
    loading = None if args.no_progress else (lambda name: loading_line(name, sys.stderr))
    try:
        res = api.solve(robot, args.path, args.solver, scheme=scenario.scheme, certify=certify, rate=rate,
                        max_rounds=max_rounds, check=not args.no_check, torque=scenario.torque,
                        friction=scenario.friction, points=scenario.points,
                        selective=scenario.discretisation == "selective", unscaled=scenario.unscaled,
                        headroom=scenario.headroom, model_set=scenario.model_set, progress=progress,
                        loading=loading, **overrides)
    finally:
        if progress is not None:
            progress.close()
    from .execution.on_plants import execute_result
    exset = execute_result(res.run, plants, exec_settings, request[1]) if request is not None else None
    # without a check, a json or yaml export is sampled at --rate (the rate a check would have run at)
    export_rate = rate if (args.export_rate is None and args.no_check and args.format != "csv") else args.export_rate
    res.save(out, overwrite=True, export_format=args.format, export_rate=export_rate, execution=exset)
    from .reports.console import execution_lines, run_lines
    lines = run_lines(res.run, out, certify)   # its last line: where the files went
    if exset is not None:
        lines[-1:-1] = execution_lines(exset)
    elif request is not None:
        lines[-1:-1] = [f"execution: {res.row['exec_reason']}"]
    print("\n".join(lines))
    executed = request is None or (exset is not None and not exset.failed)
    return 0 if res.ok and res.status != "uncertified" and executed else 1


def cmd_execute(args):
    from .execution import ExecutionSettings, execute_on_plants, plant_set
    from .execution.source import load_source
    from .reports.console import execution_lines
    from .reports.execution_files import write_execution_files
    if args.rate is not None:
        cli_checks.check_rate(args.rate)
    settings = ExecutionSettings(**cli_checks.execution_options(args))
    src = load_source(args.target, args.rate)
    plants = plant_set(src.robot, args.plants)
    exset = execute_on_plants(src.reference, src.robot, src.path, plants, settings, errors="raise", asked=args.plants)
    out = Path(args.out) if args.out else src.folder
    write_execution_files(out, exset, src.describe(), src.path, src.robot)
    h = src.header
    print(f"{src.file}: {h.get('solver', '?')} ({h.get('status', '?')}) on {src.robot.name} / {src.path.name}, "
          f"certified: {h.get('certified', '?')}; reference {src.note}")
    print("\n".join(execution_lines(exset, out)))
    return 0


def cmd_solvers(args):
    from .reports.listings import solver_lines
    for line in solver_lines():
        print(line)
    return 0


def cmd_settings(args):
    from .reports.listings import settings_text
    from .solvers import solver_class
    from .solvers.settings import make_settings
    solver_class(args.solver)   # unknown or unavailable: one line
    cli_checks.check_settings_files([args.solver])
    make_settings(args.solver)  # a broken settings file of the user's: one line, not printed as in use
    print(settings_text(args.solver), end="")
    return 0


def cmd_robots(args):
    from .reports.listings import robot_lines
    broken = 0
    for line, bad in robot_lines():
        print(line)
        broken += bad
    return 1 if broken else 0


def cmd_paths(args):
    from .reports.listings import path_lines
    for line in path_lines():
        print(line)
    return 0


def _csv_list(text, kind=str, what="value"):
    if text is None:
        return [None]
    try:
        return [kind(t.strip()) for t in str(text).split(",") if t.strip()]
    except ValueError:
        raise TotpError(f"{what} {text!r}: expected a comma-separated list") from None


def _executor(args):
    from .experiments.executors import make_executor
    return make_executor(args.jobs, args.scheduler, args.timeout, worker_wait=args.worker_wait)


def _figure_options(args, solvers=None) -> dict:
    """--figure-format and --torque-solvers as write_sweep_files and redraw_figures take them;
    `solvers` (those of the sweep, or of the results): a torque solver not among them is refused
    before anything runs or is drawn."""
    chosen = _csv_list(args.torque_solvers) if args.torque_solvers else None
    missing = [n for n in chosen or () if solvers is not None and n not in solvers]
    if missing:
        raise TotpError(f"--torque-solvers {missing[0]!r}: not among the solvers here ({', '.join(solvers)})")
    return {"figure_format": args.figure_format, "torque_solvers": chosen}


def _early_figures(jobs, out, args):
    """The torque figures drawn during the sweep (reports/early_figures.py), as run_sweep's on_row."""
    from .reports.early_figures import EarlyTorqueFigures
    return EarlyTorqueFigures(jobs, Path(out), **_figure_options(args))


def _finish_sweep(store, title, render, args, early=None):
    from .reports.console import sweep_line
    from .reports.sweep_files import write_sweep_files
    quiet = args.quiet
    figures = write_sweep_files(store, render, **_figure_options(args), early=early)
    if not quiet:
        print(sweep_line(title, store, figures))
    return 0


def cmd_compare(args):
    from .experiments.compare import CompareGrid, grid_axes, split_settings
    from .experiments.sweep import run_sweep
    from .experiments.validate import validate_jobs
    from .reports.report import sweep_report
    from .solvers import REGISTRY, solver_class
    cli_checks.check_sweep_args(args)
    cli_checks.check_compare_options(args)
    names = sorted(REGISTRY) if args.solvers == "all" else _csv_list(args.solvers)
    if not names:
        raise TotpError(f"--solvers {args.solvers!r}: name at least one solver (or all)")
    for n in names:
        solver_class(n)  # unknown names fail here, listing the registered ones
    torques, frictions = _csv_list(args.torque), _csv_list(args.friction)
    for what, vals, allowed in (("--torque", torques, TORQUE_MODES), ("--friction", frictions, FRICTION_MODES)):
        bad = [v for v in vals if v not in allowed]
        if bad:
            raise TotpError(f"{what} {bad[0]!r}: use one of {', '.join(allowed)}")
    per_solver, unused = split_settings(names, _parse_sets(args.set))   # each key to the solvers that have it
    if unused:
        raise TotpError(f"--set {unused[0]}=...: no listed solver has this setting ({', '.join(names)})")
    grids = [_parse_grid(g) for g in _csv_list(args.grid)] if args.grid else None
    points = None if args.points is None else _csv_list(args.points, int, "--points")
    levels = None if args.levels is None else _csv_list(args.levels, int, "--levels")
    points, levels, disc = grid_axes(grids, points, levels, args.selective)
    schemes, certify, rate, max_rounds = executability_from_args(args)
    request = cli_checks.execution_request(args)
    headroom = cli_checks.headroom(args)
    execute = ()
    if request is not None:   # the plant set checked once, before the sweep
        from .execution.on_plants import plant_set
        from .model.robot_file import load_robot
        ms = plant_set(load_robot(args.robot), request[1])
        plants = request[1] if ms is None or request[1] == "robot" else str(ms.source.resolve())   # any worker finds it
        execute = tuple(sorted({**request[0], "plants": plants}.items()))
    grid = CompareGrid(solvers=tuple(names), overrides=per_solver, schemes=tuple(schemes), torques=tuple(torques),
                       frictions=tuple(frictions), points=tuple(points), levels=tuple(levels), discretisation=disc,
                       repeat=args.repeat, robot=args.robot, path=args.path, certify=certify, rate=rate,
                       max_rounds=max_rounds, headroom=headroom, model_set=model_set_from_args(args),
                       execute=execute)
    cli_checks.check_compare_size(grid)
    cli_checks.check_settings_files(names)
    jobs = grid.jobs()
    _figure_options(args, names)
    out = Path(args.out) if args.out else default_results() / "compare"
    validate_jobs(jobs)
    early = _early_figures(jobs, out, args)
    store = run_sweep(jobs, out, _executor(args), args.timeout, args.rerun, args.quiet,
                      meta={"command": "compare", "argv": sys.argv[1:]}, keep_failed=args.keep_failed, on_row=early)
    return _finish_sweep(store, "compare", lambda f: sweep_report(f, "totp-bench comparison", store.read_meta()),
                         args, early)


def cmd_reproduce(args):
    from .experiments import paper
    from .experiments.sweep import run_sweep
    from .experiments.validate import validate_jobs
    from .reports.paper_report import reproduce_report
    cli_checks.check_sweep_args(args)
    grids = tuple(_csv_list(args.levels, int, "--levels")) if args.levels else paper.GRIDS
    if not grids:
        raise TotpError(f"--levels {args.levels!r}: give at least one M")
    cli_checks.check_sweep_options(args)
    cli_checks.check_reproduce_size(args.table, args.repeat, grids, args.points)
    jobs = paper.jobs_for(args.table, args.repeat, grids, args.points)
    cli_checks.check_settings_files(job.solver for job in jobs)
    _figure_options(args, list(dict.fromkeys(job.solver for job in jobs)))
    out = Path(args.out) if args.out else default_results() / "reproduce"
    validate_jobs(jobs)
    early = _early_figures(jobs, out, args)
    store = run_sweep(jobs, out, _executor(args), args.timeout, args.rerun, args.quiet,
                      meta={"command": "reproduce", "argv": sys.argv[1:]}, keep_failed=args.keep_failed, on_row=early)
    return _finish_sweep(store, f"reproduce {args.table}",
                         lambda f: reproduce_report(f, args.table, meta=store.read_meta()), args, early)


def cmd_check(args):
    import math
    from .evaluation.check_file import check_trajectory_file
    from .reports.console import check_lines
    if args.tolerance is not None and not (math.isfinite(args.tolerance) and args.tolerance >= 0):
        raise TotpError(f"--tolerance {args.tolerance}: must be a percentage >= 0")
    if args.rate is not None:
        cli_checks.check_rate(args.rate)
    rep, info = check_trajectory_file(args.trajectory, args.robot, args.path, args.torque, args.friction,
                                      rate=args.rate, scheme=args.scheme, tolerance=args.tolerance)
    setup = info["setup"]
    print("\n".join(check_lines(args.trajectory, rep, info, setup)))
    return 0 if rep.executable(setup.tolerance) else 1


def cmd_plot(args):
    from .experiments.store import ResultStore
    from .locations import file_kind
    from .reports.sweep_files import redraw_figures
    d = Path(args.results)
    if file_kind(d / "results.csv") == "missing":
        raise TotpError(f"{d}: no results.csv here (run compare or reproduce first)")
    store = ResultStore(d)    # read and checked whole: a file that is not a results file is one line
    if not len(store.frame):
        raise TotpError(f"{store.csv}: no finished run in it (a header only): nothing to plot")
    for f in redraw_figures(store, **_figure_options(args, list(dict.fromkeys(store.frame.solver)))):
        print(f)
    return 0


def add_figure_args(p):
    p.add_argument("--figure-format", default="png", type=str.lower, choices=FIGURE_FORMATS,
                   help="the figures' file format: png (default), pdf or svg")
    p.add_argument("--torque-solvers", default=None, metavar="a,b",
                   help="torque figures of these solvers only (default: one per solver)")


def add_sweep_args(p, default_repeat):
    """The sweep options; default_repeat None: no --repeat (one run each)."""
    if default_repeat is None:
        p.set_defaults(repeat=1)
    else:
        p.add_argument("--repeat", type=int, default=default_repeat, help="runs per combination (seeds 0..R-1)")
    p.add_argument("--jobs", type=int, default=1, help="parallel runs on this machine (process pool)")
    p.add_argument("--scheduler", default=None, help="Dask scheduler address tcp://HOST:PORT")
    p.add_argument("--timeout", type=float, default=None,
                   help="per-run timeout [s]; a late run is a failed row" + (" (default: the set's time_limit)"
                                                                          if default_repeat is None else ""))
    p.add_argument("--rerun", action="store_true", help="run again the rows already in the results")
    p.add_argument("--keep-failed", action="store_true",
                   help="keep the failed rows of an earlier run as done (default: a rerun retries them)")
    p.add_argument("--worker-wait", type=float, default=60.0,
                   help="with --scheduler: end the sweep after this many seconds without any Dask worker "
                        "(the rows not run stay absent, so a rerun does them), and wait at most this long "
                        "(30 s at most) to reach the scheduler [s, default 60]")
    p.add_argument("--quiet", action="store_true", help="no progress bar or summary")
    p.add_argument("--out", default=None, help=f"output folder (default ./{RESULTS}/COMMAND)")


def add_benchmark_parser(sub):
    b = sub.add_parser("benchmark", help="a test set of instances x solvers x settings, scored as qpbenchmark "
                                         "scores solvers: report.md, summary.csv, performance profiles")
    b.add_argument("set_name", nargs="?", default=None, metavar="SET", help="a test set name or file (--list: the sets)")
    b.add_argument("--list", action="store_true", help="list the test sets on the search path and their sizes")
    b.add_argument("--solvers", default=None,
                   help="comma-separated solvers, or all (default: the set's), non-learners, learners")
    b.add_argument("--settings", default=None, metavar="default,high-accuracy,...",
                   help="comma-separated settings: default, high-accuracy, mid-accuracy, low-accuracy (default: default)")
    b.add_argument("--set", action="append", metavar="KEY=VALUE", help="a solver setting over every settings")
    b.add_argument("--certify", type=float, default=None, metavar="TOL",
                   help="certified refinement of every run; executable = certified within TOL %% at --rate")
    b.add_argument("--rate", type=float, default=1000.0, help="controller rate of the check [Hz] (default 1000)")
    add_execution_args(b, "benchmark")
    add_sweep_args(b, None)   # an instance fixes its seed: no --repeat
    b.add_argument("--in-process", action="store_true",
                   help="run here, one after the other, not in a worker process: nothing stops a run at the time "
                        "limit, which then applies when scoring (a run over it counts as failed)")
    b.add_argument("--figure-format", default="png", type=str.lower, choices=FIGURE_FORMATS,
                   help="the profiles' file format: png (default), pdf or svg")
    b.set_defaults(func=_cmd_benchmark)


def _cmd_benchmark(args):
    from .cli_benchmark import cmd_benchmark
    return cmd_benchmark(args)


class OneLineParser(argparse.ArgumentParser):
    """argparse with its usage errors as one line on stderr, exit 2, as every other bad input."""

    def error(self, message):
        self.exit(EXIT_USAGE, f"totp-bench: error: {one_line(message)} (see {one_line(self.prog)} --help)\n")


def build_parser():
    p = OneLineParser(prog="totp-bench", description="Time-optimal path tracking bench (Xiao et al. and the field's solvers)")
    sub = p.add_subparsers(dest="command", required=True)
    r = sub.add_parser("run", help="solve the scenario with one solver, check it, write results")
    r.add_argument("--solver", required=True)
    add_scenario_args(r)
    r.add_argument("--seed", type=int, default=None)
    r.add_argument("--prior", default=None, choices=["true", "false"], help="learners: prior knowledge on/off")
    r.add_argument("--set", action="append", metavar="KEY=VALUE", help="override a solver setting")
    r.add_argument("--out", default=None, help=f"output folder (default ./{RESULTS}/runs/SOLVER, or SOLVER-2, -3, ... "
                                               "when it holds a run); a folder that holds a run is refused")
    r.add_argument("--overwrite", action="store_true", help="replace the run in --out (or in runs/SOLVER)")
    r.add_argument("--format", default="csv", choices=EXPORT_FORMATS,
                   help="the controller-rate file: csv (default), json or ros-yaml (trajectory_msgs/JointTrajectory "
                        "fields); a json or yaml file is written beside the checked trajectory_<rate>hz.csv")
    r.add_argument("--export-rate", type=float, default=None, metavar="HZ",
                   help="the export's sample rate (default: the check's --rate); the check stays at --rate")
    r.add_argument("--no-check", action="store_true", help="skip the independent 1 kHz torque check")
    r.add_argument("--no-progress", "--quiet", dest="no_progress", action="store_true",
                   help="no progress line on stderr while a learner runs (by default: one line rewritten in place "
                        "on a terminal; into a log, a line after 5 s, then at growing intervals up to 60 s)")
    add_executability_args(r)
    add_planning_args(r)
    add_execution_args(r, "run")
    r.set_defaults(func=cmd_run)
    s = sub.add_parser("solvers", help="list the registered solvers and what each represents exactly")
    s.set_defaults(func=cmd_solvers)
    st = sub.add_parser("settings", help="a solver's settings and their defaults, as a settings file")
    st.add_argument("solver")
    st.set_defaults(func=cmd_settings)
    rb = sub.add_parser("robots", help="list the robots on the search path (TOTP_BENCH_HOME, then the package)")
    rb.set_defaults(func=cmd_robots)
    pa = sub.add_parser("paths", help="list the path files on the search path (TOTP_BENCH_HOME, then the package)")
    pa.set_defaults(func=cmd_paths)
    cli_robot.add_commands(sub)   # check-robot, pose
    c = sub.add_parser("compare", help="every (solver, scenario, grid, seed) combination: results.csv, report.md, figures")
    c.add_argument("--solvers", default="all", help="all, or a comma-separated list")
    c.add_argument("--robot", default="gsk_rb03a1")
    c.add_argument("--path", default=None)
    c.add_argument("--torque", default="speed-dependent", help="comma-separated torque modes")
    c.add_argument("--friction", default="full", help="comma-separated friction modes")
    c.add_argument("--points", default=None, help="comma-separated N (uniform unless --selective)")
    c.add_argument("--selective", action="store_true")
    c.add_argument("--levels", default=None, help="comma-separated M for the grid solvers")
    c.add_argument("--grid", default=None, help="comma-separated NxM (selective N)")
    c.add_argument("--set", action="append", metavar="KEY=VALUE")
    add_executability_args(c, sweep=True)
    add_planning_args(c)
    add_execution_args(c, "compare")
    add_sweep_args(c, 1)
    add_figure_args(c)
    c.set_defaults(func=cmd_compare)
    rp = sub.add_parser("reproduce", help="the paper's Tables 1-4 beside its published numbers")
    rp.add_argument("table", choices=["table1", "table2", "table3", "table4", "all"])
    rp.add_argument("--points", type=int, default=None, help="small uniform N instead of the paper's 527 selective")
    rp.add_argument("--levels", default=None, help="comma-separated M instead of 500,1000,1500,2000")
    add_sweep_args(rp, 10)
    add_figure_args(rp)
    rp.set_defaults(func=cmd_reproduce)
    add_benchmark_parser(sub)
    ck = sub.add_parser("check", help="independent torque check of a trajectory.csv or trajectory_<rate>hz.csv "
                                      "(ours or another tool's)")
    ck.add_argument("trajectory")
    ck.add_argument("--robot", default=None, help="default: the file's header, else gsk_rb03a1")
    ck.add_argument("--path", default=None, help="default: the file's header, else the robot's default path")
    ck.add_argument("--torque", choices=TORQUE_MODES, default=None, help="default: the header's, else speed-dependent")
    ck.add_argument("--friction", choices=FRICTION_MODES, default=None, help="default: the header's, else full")
    ck.add_argument("--tolerance", type=float, default=None,
                    help="allowed violation of any torque or speed limit, anywhere at the check rate [%%] "
                         "(default: the header's, i.e. the run's --certify or verdict tolerance, else 0.5)")
    ck.add_argument("--rate", type=float, default=None,
                    help="controller rate of the check between grid points [Hz] (default: the header's, else 1000)")
    ck.add_argument("--scheme", choices=SCHEMES, default=None,
                    help="where the limits count as imposed: each segment's start, or both ends "
                         "(default: the header's, else collocation)")
    ck.set_defaults(func=cmd_check)
    ex = sub.add_parser("execute", help="execute a run's trajectory in closed loop on the robot and on every plant of "
                                        "a model set: execution.csv, execution.json, figures (docs/execution.md)")
    ex.add_argument("target", metavar="RUN_DIR|TRAJECTORY_<rate>hz.csv",
                    help="a folder written by `totp-bench run`, or a trajectory file with its header")
    add_execution_args(ex, "execute")
    ex.add_argument("--rate", type=float, default=None, metavar="HZ",
                    help="controller rate [Hz] (default: the file's; a run folder's trajectory.csv is resampled "
                         "at another rate)")
    ex.add_argument("--out", default=None, help="output folder (default: the run folder, or the file's folder)")
    ex.set_defaults(func=cmd_execute)
    pl = sub.add_parser("plot", help="regenerate the figures of a results folder without re-solving")
    pl.add_argument("results")
    add_figure_args(pl)
    pl.set_defaults(func=cmd_plot)
    return p


def _warning_line(message, category, filename, lineno, line=None):
    """A warning of ours (a TotpError's sibling: a tool_rotation re-orthonormalised, ...) as one
    line, like the errors; any other warning as Python writes it."""
    if category.__module__.startswith("totp_bench"):
        return f"totp-bench: warning: {one_line(message)}\n"
    return _PYTHON_FORMAT(message, category, filename, lineno, line)


_PYTHON_FORMAT = warnings.formatwarning


def main(argv=None):
    parser = build_parser()
    args = parser.parse_args(argv)
    warnings.formatwarning = _warning_line
    try:
        return args.func(args)
    except TotpError as exc:
        print(f"totp-bench: error: {one_line(exc)}", file=sys.stderr)
        return EXIT_USAGE
    except KeyboardInterrupt as exc:   # a sweep says what it kept
        print("totp-bench: interrupted" + (f": {one_line(exc)}" if str(exc) else ""), file=sys.stderr)
        return 130
    except BrokenPipeError:  # output piped into head & co.
        sys.stderr.close()
        return 0
    except OSError as exc:  # an output folder that cannot be written, a file that cannot be read
        where = f"{exc.filename}: " if exc.filename else ""
        print(one_line(f"totp-bench: error: {where}{' '.join(str(exc.strerror or exc).split())}"), file=sys.stderr)
        return EXIT_USAGE
    finally:
        warnings.formatwarning = _PYTHON_FORMAT


if __name__ == "__main__":
    sys.exit(main())
