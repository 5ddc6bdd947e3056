"""Checks of the command line before anything runs, apart from cli.py: options that contradict
each other (where one would silently win), empty lists, settings files with keys outside their
[settings] table, the bounds on the check rate, the sweep options (--jobs, --repeat, --timeout,
--scheduler, --worker-wait), a run's grid size and a sweep's run count. Each refusal is a
TotpError naming the options or the file (the CLI: one line on stderr, exit 2)."""

import math
import re

from .errors import TotpError

SCHEDULER = re.compile(r"(tcp|tls|ws|wss|ucx)://[^\s:/]+:\d{1,5}")   # Dask's network protocols (not inproc)
MAX_JOBS = 256   # --jobs: local processes at once


def check_rate(rate: float, option: str = "--rate"):
    from .evaluation.check_setup import rate_problem
    bad = rate_problem(rate, option)
    if bad:
        raise TotpError(bad)


def check_sweep_args(args):
    """`compare` and `reproduce`: --jobs, --repeat, --timeout, --scheduler, --worker-wait."""
    if not 1 <= args.jobs <= MAX_JOBS:
        raise TotpError(f"--jobs {args.jobs}: must lie in [1, {MAX_JOBS}] (one process per job on this machine; "
                        "more machines: --scheduler)")
    if args.repeat < 1:
        raise TotpError(f"--repeat must be >= 1, got {args.repeat}")
    if args.timeout is not None and not (math.isfinite(args.timeout) and args.timeout > 0):
        raise TotpError(f"--timeout {args.timeout}: must be a positive number of seconds")
    if args.scheduler is not None and not SCHEDULER.fullmatch(args.scheduler):
        raise TotpError(f"--scheduler {args.scheduler!r}: expected an address like tcp://HOST:PORT")
    if not (math.isfinite(args.worker_wait) and args.worker_wait > 0):
        raise TotpError(f"--worker-wait {args.worker_wait}: must be a positive number of seconds")


def check_grid_options(args):
    """--grid NxM gives N and M: with --points or --levels one of them would silently win."""
    if args.grid is None:
        return
    for opt, val in (("--points", args.points), ("--levels", args.levels)):
        if val is not None:
            raise TotpError(f"--grid {args.grid} and {opt} {val}: --grid gives N and M, drop {opt}")


def check_run_options(args):
    """`run`: --grid against --points/--levels, --unscaled, and each setting given once."""
    check_grid_options(args)
    if args.unscaled and not args.selective:
        raise TotpError("--unscaled needs --selective (the paper's raw thresholds of the selective discretisation)")
    if args.unscaled and (args.points is not None or args.grid is not None):
        opt = f"--points {args.points}" if args.points is not None else f"--grid {args.grid}"
        raise TotpError(f"--unscaled and {opt}: --unscaled takes the paper's raw thresholds, no target N; drop one")
    sets = set_keys(args.set)
    for opt, key, given in (("--seed", "seed", args.seed), ("--prior", "prior", args.prior),
                            ("--levels" if args.grid is None else "--grid", "levels",
                             args.levels if args.grid is None else args.grid)):
        if given is not None and key in sets:
            raise TotpError(f"{opt} {given} and --set {key}={sets[key]}: give {key} once")


def check_sweep_options(args):
    """`compare` and `reproduce`: --rerun and --keep-failed exclude each other."""
    if args.rerun and args.keep_failed:
        raise TotpError("--rerun runs every row again, so --keep-failed has nothing to keep: drop one")


def check_compare_options(args):
    """`compare`: the sweep options, --grid, the lists (none empty) and the --set keys that the
    sweep sets itself."""
    check_sweep_options(args)
    check_grid_options(args)
    for opt in ("points", "levels", "grid", "torque", "friction", "scheme"):
        text = getattr(args, opt)
        if text is not None and not [t for t in str(text).split(",") if t.strip()]:
            raise TotpError(f"--{opt} {text!r}: an empty list; give at least one value")
    sets = set_keys(args.set)
    if "seed" in sets:
        raise TotpError(f"--set seed={sets['seed']}: compare gives each run its seed (0 .. R-1 of --repeat); drop it")
    given = args.levels if args.grid is None else args.grid
    if given is not None and "levels" in sets:
        raise TotpError(f"{'--levels' if args.grid is None else '--grid'} {given} and --set levels={sets['levels']}: "
                        "give levels once")


def set_keys(items) -> dict:
    """key -> value of the --set items; a key given twice is refused (the last would win)."""
    out = {}
    for item in items or []:
        if "=" not in item:
            raise TotpError(f"--set {item!r}: expected key=value")
        key, val = (t.strip() for t in item.split("=", 1))
        if key in out:
            raise TotpError(f"--set {key}={out[key]} and --set {key}={val}: give each setting once")
        out[key] = val
    return out


def check_settings_files(names):
    """The settings file of each solver named (on the search path), if any: every key inside its
    [settings] table (a key beside the table would be ignored). The values are checked where the
    settings are made (solvers/settings.py)."""
    from .solvers.settings import settings_file, settings_table
    for name in sorted(set(names)):
        path = settings_file(name)
        if path is not None:
            settings_table(path)


def check_compare_size(grid):
    """The run count of a `compare` (experiments.compare.CompareGrid: solvers x schemes x torques x
    frictions x N x M of the grid solvers x repeat) within experiments.validate.MAX_JOBS, before
    its job list is built."""
    from .experiments.validate import check_job_count
    check_job_count(grid.count(), f"compare: {len(grid.solvers)} solver(s), {len(grid.schemes)} scheme(s), "
                                  f"{len(grid.torques)} torque mode(s), {len(grid.frictions)} friction mode(s), "
                                  f"{len(grid.points)} N, {len(grid.levels)} M, --repeat {grid.repeat}")


def check_reproduce_size(table, repeat, grids, points):
    """The run count of `reproduce` within MAX_JOBS, before its job list is built: the paper's job
    lists grow linearly with --repeat, so two small lists give it exactly."""
    from .experiments import paper
    from .experiments.validate import check_job_count
    one, two = (len(paper.jobs_for(table, r, grids, points)) for r in (1, 2))
    check_job_count(one + (repeat - 1) * (two - one), f"reproduce {table} --repeat {repeat}")


EXECUTION_OPTIONS = {"mode": "--mode", "bandwidth": "--bandwidth", "setpoints": "--setpoints",
                     "substeps": "--substeps", "torque_rate": "--torque-rate"}   # ExecutionSettings field -> option


def execution_options(args) -> dict:
    """The execution settings given (ExecutionSettings fields -> values), each checked by
    ExecutionSettings and refused as one line naming its option."""
    from .execution.settings import ExecutionError, ExecutionSettings
    given = {k: getattr(args, k) for k in EXECUTION_OPTIONS if getattr(args, k, None) is not None}
    for key, val in given.items():
        try:
            ExecutionSettings(**{key: val})
        except ExecutionError as exc:
            why = str(exc).split(": ", 1)[-1]
            raise TotpError(f"{EXECUTION_OPTIONS[key]} {val:g}: {why}" if isinstance(val, float) else
                            f"{EXECUTION_OPTIONS[key]} {val}: {why}") from None
    return given


def execution_request(args):
    """`run` and `compare`: (settings, plants) of --execute (None without it); an execution option
    without --execute is refused (it would be ignored)."""
    if not args.execute:
        stray = [opt for key, opt in (*EXECUTION_OPTIONS.items(), ("plants", "--plants"))
                 if getattr(args, key, None) is not None]
        if stray:
            raise TotpError(f"{stray[0]} sets how the trajectory is executed in closed loop: add --execute "
                            "(or drop it)")
        return None
    if getattr(args, "no_check", False):
        raise TotpError("--execute runs the trajectory of the check at the controller rate: drop --no-check")
    return execution_options(args), args.plants


def headroom(args) -> tuple:
    """--headroom torque=F,speed=F as the (torque, speed) pair of a Scenario (problem.models.Headroom)."""
    from .problem.models import Headroom
    text = getattr(args, "headroom", None)
    return tuple(Headroom.parse(text)) if text is not None else (0.0, 0.0)
