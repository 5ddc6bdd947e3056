"""The public Python API (re-exported by totp_bench/__init__.py): the CLI's `run` and `compare` as
functions, with the CLI's names.

    import totp_bench as tb
    res = tb.solve("gsk_rb03a1", solver="reachability", scheme="interpolation", certify=0.5)
    res.status, res.T, res.computation_time, res.executable
    q = res.trajectory(0.1); qd = res.trajectory(0.1, order=1); tau = res.trajectory.torque(0.1)
    df = tb.compare("gsk_rb03a1", solvers=["reachability", "toppra", "socp"], points=200)
    bench = tb.benchmark("paper", solvers="non-learners"); bench.summary

`robot` is a robot name (totp-bench robots), a robot folder, or a Robot (tb.load_robot, or
tb.robot_from_urdf in Python); `path` a path name, a path file, a JointPath (tb.load_path, or the
builders of model/path_build.py: tb.cartesian_waypoints, tb.circle, tb.stadium,
tb.joint_waypoints) or None (the robot's default path). Every bad input raises a TotpError
subclass with the one-line message the CLI prints. docs/api.md is the tutorial."""

import dataclasses
from pathlib import Path
from typing import NamedTuple

import numpy as np
import pandas as pd

from .errors import TotpError

SUMMARY_FIELDS = ("status", "T", "computation_time", "executable", "certified", "max_violation_pct")


def robot_of(robot):
    """A Robot from a name, a folder or a Robot."""
    from .model.robot import Robot
    if isinstance(robot, Robot):
        return robot
    if not isinstance(robot, (str, Path)):
        raise TotpError(f"robot {robot!r}: give a robot name, a robot folder or a Robot")
    from .model.robot_file import load_robot
    return load_robot(robot)


def path_of(path, robot):
    """A JointPath from None (the robot's default path), a name, a file or a JointPath (of this
    robot: a Cartesian path's IK runs on the robot it was built for)."""
    from .model.path import JointPath
    if isinstance(path, JointPath):
        if getattr(path, "n", robot.nq) != robot.nq:
            raise TotpError(f"path {path.name}: {path.n} joints, robot {robot.name} has {robot.nq}")
        own = getattr(path, "robot", None)
        if own is not None and own is not robot and (own.name, str(own.folder)) != (robot.name, str(robot.folder)):
            raise TotpError(f"path {path.name}: built for robot {own.name} ({own.folder}), not {robot.name}: "
                            "build it again with this robot")
        return path
    if path is not None and not isinstance(path, (str, Path)):
        raise TotpError(f"path {path!r}: give a path name, a path file or a path object (tb.load_path, tb.stadium, "
                        "tb.circle, tb.cartesian_waypoints, tb.joint_waypoints)")
    from .problem.scenario import load_scenario_path
    return load_scenario_path(robot, None if path is None else str(path))


def path_source(path, given, robot) -> str:
    """What run.json and the trajectory files record as the path used: the file (the one given,
    the robot's default, or the one a path object was loaded from), else the path's name (built
    in Python: reports.run_files.BUILT_IN_PYTHON)."""
    from .reports.run_files import BUILT_IN_PYTHON
    src = getattr(path, "source", "") or ""
    if src:
        return str(Path(src).resolve())
    if isinstance(given, (str, Path)):
        from .model.path_file import find_path_file
        return str(find_path_file(given).resolve())
    if given is None and robot.default_path is not None:
        return str(Path(robot.default_path).resolve())
    return f"{path.name} {BUILT_IN_PYTHON}"


def _headroom(headroom) -> tuple:
    """(torque, speed) fractions from None, 'torque=0.1,speed=0.05', a dict or a pair."""
    from .problem.models import Headroom
    if headroom is None:
        return (0.0, 0.0)
    if isinstance(headroom, str):
        return tuple(Headroom.parse(headroom, "headroom"))
    try:
        hr = Headroom(**headroom) if isinstance(headroom, dict) else Headroom(*headroom)
    except TypeError:
        raise TotpError(f"headroom {headroom!r}: give torque and speed fractions ('torque=0.1,speed=0.05', "
                        "{'torque': 0.1, 'speed': 0.05} or (0.1, 0.05))") from None
    return tuple(hr.checked())


def discrete_problem(robot="gsk_rb03a1", path=None, *, torque="speed-dependent", friction="full", points=None,
                     selective=False, unscaled=False, scheme="collocation", headroom=None, model_set=None):
    """The DiscreteProblem of a robot and path: N points (`points`; uniform, or the selective
    target with selective=True; default: selective, the paper's 527), the torque and friction
    modes, the constraint scheme, planning headroom ('torque=0.1,speed=0.05', a dict or a pair)
    and a model set to plan robustly on (a name, a file, or "robot": the robot's own plants.toml)."""
    from .execution.on_plants import model_set_path
    from .problem.scenario import Scenario, build
    rb = robot_of(robot)
    pa = path_of(path, rb)
    hr = _headroom(headroom)
    disc = "uniform" if (points is not None and not selective) else "selective"
    if unscaled and not (selective and points is None):
        raise TotpError("unscaled: the paper's raw selective thresholds take no points; give selective=True "
                        "and no points (--selective --unscaled)")
    sc = Scenario(robot=str(rb.folder), path=None, torque=torque, friction=friction, discretisation=disc,
                  points=points, unscaled=unscaled, scheme=scheme, headroom=hr,
                  model_set=None if model_set is None else str(model_set_path(rb, str(model_set))))
    return build(sc, robot=rb, path=pa)


def _number(column: str, doc: str) -> property:
    """A Result attribute: its summary row's `column` as a float (a blank cell: nan)."""
    def get(self) -> float:
        v = self.row.get(column, "")
        return float(v) if v not in ("", None) else float("nan")
    return property(get, doc=doc)


@dataclasses.dataclass
class Result:
    """One solve, checked (evaluation.run.RunResult), with its summary figures as attributes and
    its trajectory as a function of time (TimedTrajectory)."""
    run: object                    # evaluation.run.RunResult
    scenario: dict                 # what run.json records: robot, path actually used, limits, N, scheme
    _trajectory: object = None

    @property
    def row(self) -> dict:
        """The summary row (the columns of summary.csv and of a compare's results.csv)."""
        return self.run.row

    @property
    def status(self) -> str:
        return self.run.solution.status

    @property
    def ok(self) -> bool:
        return bool(self.run.solution.ok)

    T = _number("execution_time", "The execution time [s] (nan for a failed solve).")
    computation_time = _number("computation_time", "build_time + solve_time [s], the solver's own timers.")
    build_time = _number("build_time", "The solver's set-up [s].")
    solve_time = _number("solve_time", "The solve [s].")
    load_time = _number("load_time", "The one-off warm-up that loaded compiled code [s], not in computation_time.")
    max_violation_pct = _number("max_violation_pct", "The check's worst violation [% of the limit].")

    @property
    def executable(self) -> bool | None:
        """The check's verdict at its rate (None without a check)."""
        v = self.row.get("executable", "")
        return None if v == "" else bool(v)

    @property
    def certified(self) -> bool | None:
        """With certify: whether the certification passed (None when not asked)."""
        v = self.row.get("certified", "")
        return None if v == "" else bool(v)

    @property
    def check(self):
        """The independent check (evaluation.checker.CheckReport) or None."""
        return self.run.check

    @property
    def problem(self):
        """The problem solved (after certified refinement: the refined one)."""
        return self.run.problem

    @property
    def solution(self):
        return self.run.solution

    @property
    def trajectory(self):
        """q, qd, qdd and the torque at any time (evaluation.timed.TimedTrajectory); a failed
        solve has none (TotpError)."""
        if not self.ok:
            raise TotpError(f"{self.row['solver']}: {self.status} ({self.run.solution.reason or 'no profile'}): "
                            "no trajectory")
        if self._trajectory is None:
            from .evaluation.timed import TimedTrajectory
            sol = self.run.solution
            self._trajectory = TimedTrajectory.of_problem(self.problem, sol.s, sol.sd, name=sol.solver)
        return self._trajectory

    def summary(self) -> dict:
        return {k: getattr(self, k) for k in SUMMARY_FIELDS}

    def __repr__(self):
        s = self.row
        return (f"Result({s['solver']} on {s['robot']} / {s['path']}: {self.status}, T = {self.T:.6g} s, "
                f"computation {self.computation_time:.3g} s, executable {self.executable})")

    def execute(self, plants=None, **settings):
        """Execute the trajectory in closed loop (execution/: the controller at the check's rate on
        the robot, and on every plant of the model set `plants`: a name, a file or "robot");
        `settings` those of execution.ExecutionSettings (mode, bandwidth, setpoints, substeps,
        torque_rate). Returns the execution.on_plants.ExecutionSet, which save(execution=...)
        writes."""
        from .execution import ExecutionSettings, plant_set
        from .execution.on_plants import execute_result
        if self.run.check is None:
            raise TotpError("execute: the run has no check at a controller rate (solve with check=True)")
        known = {f.name for f in dataclasses.fields(ExecutionSettings)}
        unknown = sorted(set(settings) - known)
        if unknown:
            raise TotpError(f"execute: unknown setting {unknown[0]!r} (known: {', '.join(sorted(known))})")
        exset = execute_result(self.run, plant_set(self.problem.robot, plants), ExecutionSettings(**settings), plants)
        if exset is None or exset.failed:
            raise TotpError(f"execute: {self.row.get('exec_reason') or 'the execution failed'}")
        return exset

    def save(self, folder, overwrite=False, export_format="csv", export_rate=None, execution=None):
        """Write the run's files into `folder` (reports/run_files.py: summary, trajectory.csv, the
        checked trajectory_<rate>hz.csv, and an export in `export_format` csv|json|ros-yaml at
        `export_rate` Hz (default: the check's rate; without a check, 1 kHz)); a folder that holds
        a run already is refused unless overwrite. Returns the files written."""
        from .reports.run_files import check_run_folder, write_run
        folder = Path(folder)
        check_run_folder(folder, overwrite)
        return write_run(folder, self.run, scenario=self.scenario, execution=execution, export_format=export_format,
                         export_rate=export_rate)


def check_run_options(certify=None, check=True, rate=1000.0, max_rounds=10):
    """The options of a checked run (solve, compare, the CLI's run and compare): certify a positive
    percentage (and the check on), rate a controller rate, max_rounds at least 1; else a TotpError
    naming the option."""
    import math
    import numbers
    from .evaluation.check_setup import rate_problem
    if certify is not None and not (isinstance(certify, numbers.Real) and math.isfinite(certify) and certify > 0):
        raise TotpError(f"certify {certify!r}: the tolerance must be a positive percentage")
    if certify is not None and not check:
        raise TotpError("certify needs the check: drop check=False (--no-check)")
    bad = rate_problem(rate, "rate")
    if bad:
        raise TotpError(bad)
    if not (isinstance(max_rounds, numbers.Integral) and not isinstance(max_rounds, bool) and max_rounds >= 1):
        raise TotpError(f"max_rounds {max_rounds!r}: must be a whole number of solves, at least 1")


def solve(robot="gsk_rb03a1", path=None, solver="reachability", *, scheme="collocation", certify=None,
          rate=1000.0, max_rounds=10, check=True, torque="speed-dependent", friction="full", points=None,
          selective=False, unscaled=False, headroom=None, model_set=None, progress=None, loading=None,
          **settings) -> Result:
    """Solve one problem with one solver, check it independently and return a Result (the CLI's
    `run`; the same names: `scheme`, `certify` TOL [%], `rate` [Hz] of the check, `max_rounds`,
    `points`, `selective`, `headroom`, `model_set`). `settings` are the solver's (totp-bench
    settings SOLVER: levels, seed, prior, episodes, ...)."""
    from .evaluation.run import run
    from .solvers.settings import make_solver
    check_run_options(certify, check, rate, max_rounds)
    sv = make_solver(solver, settings)
    rb = robot_of(robot)
    pr = discrete_problem(rb, path, torque=torque, friction=friction, points=points, selective=selective, unscaled=unscaled,
                 scheme=scheme, headroom=headroom, model_set=model_set)
    _check_grid_size(sv, pr)
    result = run(pr, sv, check=check, rate=float(rate), certify=certify, max_rounds=int(max_rounds), keep_samples=True,
                 progress=progress, loading=loading)
    scenario = {"robot": rb.name, "robot_folder": str(rb.folder), "path": path_source(pr.path, path, rb),
                "torque": torque, "friction": friction, "discretisation": pr.disc.kind,
                "points": points, "unscaled": unscaled, "scheme": scheme, "headroom": [float(x) for x in pr.headroom],
                "model_set": None if model_set is None else str(model_set)}
    return Result(result, scenario)


def _listed(value) -> list:
    """A CLI-style list: 'a,b', 'a', or a list of names."""
    if isinstance(value, str):
        return [v.strip() for v in value.split(",") if v.strip()]
    return list(value)


def compare(robot="gsk_rb03a1", path=None, solvers="all", *, scheme="collocation", certify=None, rate=1000.0,
            max_rounds=10, torque="speed-dependent", friction="full", points=None, selective=False,
            headroom=None, model_set=None, settings=None) -> pd.DataFrame:
    """Every solver on one robot and path, in this process (the CLI's `compare`, without its
    sweep machinery): `scheme`, `torque` and `friction` a value or a list ('a,b' as on the CLI);
    the problem is built once per combination and every solver gets the same one; a solver that
    cannot take it, or whose backend is missing, is a failed row with its reason, and the others
    go on. Returns the summary rows (the columns of results.csv) as a DataFrame, one per solver
    and combination. `settings`: {solver: {key: value}}. For sweeps over N, grids and seeds, in
    parallel, resumable, with report and figures: `totp-bench compare` (experiments/)."""
    import itertools
    from .evaluation.run import run
    from .solvers import REGISTRY, UNAVAILABLE
    from .solvers.settings import make_solver
    check_run_options(certify, True, rate, max_rounds)
    every = solvers == "all"
    names = sorted(REGISTRY) if every else _listed(solvers)
    if not names:
        raise TotpError("compare: name at least one solver (or 'all')")
    unknown = [n for n in (settings or {}) if n not in names]
    if unknown:
        raise TotpError(f"compare: settings for {unknown[0]!r}, which is not among the solvers compared")
    made = {n: make_solver(n, (settings or {}).get(n)) for n in names if n not in UNAVAILABLE}
    rb = robot_of(robot)
    rows = []
    for sc, tq, fr in itertools.product(_listed(scheme), _listed(torque), _listed(friction)):
        pr = discrete_problem(rb, path, torque=tq, friction=fr, points=points, selective=selective, scheme=sc,
                              headroom=headroom, model_set=model_set)
        for name in names:
            base = {"solver": name, "robot": rb.name, "path": pr.path.name, "scheme": sc, "torque": tq,
                    "friction": fr, "status": "failed"}
            if name in UNAVAILABLE:     # named, or one of 'all': the row says why it did not run
                rows.append({**base, "reason": f"unavailable: {UNAVAILABLE[name]}"})
                continue
            try:
                _check_grid_size(made[name], pr)
                rows.append(run(pr, made[name], rate=float(rate), certify=certify, max_rounds=int(max_rounds)).row)
            except TotpError as exc:   # a solver that cannot take this problem: a failed row, the others go on
                rows.append({**base, "reason": str(exc)})
    from .evaluation.run import SUMMARY_COLUMNS
    return typed(pd.DataFrame(rows).reindex(columns=SUMMARY_COLUMNS))


def typed(frame: pd.DataFrame) -> pd.DataFrame:
    """Summary rows as a table: blank cells ("", None) as NaN, and a column of numbers (and
    blanks) as floats, as results.csv reads back."""
    out = {}
    for col in frame.columns:
        values = frame[col].astype(object).where(~frame[col].isin(["", None]), np.nan)
        try:
            out[col] = pd.to_numeric(values)
        except (ValueError, TypeError):
            out[col] = values
    return pd.DataFrame(out, index=frame.index)


def _check_grid_size(solver, problem):
    """A grid solver's N x (M + 1) within solvers.settings.MAX_GRID_CELLS (the memory it costs)."""
    from .solvers.settings import grid_size_problem
    bad = grid_size_problem(problem.N, getattr(solver.settings, "levels", None)) if solver.capabilities.grid else ""
    if bad:
        raise TotpError(bad)


class BenchmarkResult(NamedTuple):
    """What `benchmark` returns: the per (settings, solver) summary, every scored run, each
    instance's reference T, and the folder holding results.csv, report.md and the profiles."""
    summary: pd.DataFrame
    runs: pd.DataFrame
    references: pd.DataFrame
    folder: Path


def benchmark(test_set, solvers=None, settings="default", *, out=None, jobs=1, timeout=None, certify=None,
              rate=1000.0, overrides=None, in_process=None, figure_format="png", quiet=True) -> BenchmarkResult:
    """The CLI's `benchmark SET` (docs/benchmark.md): `test_set` a set name or file, `solvers` a
    list or 'all' / 'non-learners' / 'learners' (None: the set's), `settings` a list of qpbenchmark
    settings names, `overrides` {solver: {key: value}} over every settings. `out` (default
    ./totp-bench-results/benchmark/SET) is resumed: the runs already there are not run again.
    `in_process` (default: when jobs is 1 and no timeout is given) runs here, the time limit then
    applied when scoring; else in `jobs` worker processes that stop a run at the time limit."""
    from .experiments.benchmark import BenchmarkPlan, check_overrides, choose_settings, choose_solvers, validate_plan
    from .experiments.executors import make_executor
    from .experiments.sweep import run_sweep
    from .experiments.testset import load_set
    from .locations import default_results
    from .reports.benchmark_files import write_benchmark_files
    ts = load_set(test_set)
    names = choose_solvers(solvers if solvers is None or isinstance(solvers, str) else ",".join(solvers), ts)
    chosen = choose_settings(settings if isinstance(settings, str) else ",".join(settings))
    bad = [n for n in (overrides or {}) if n not in names]
    if bad:
        raise TotpError(f"benchmark: overrides for {bad[0]!r}, which is not among the solvers ({', '.join(names)})")
    for kv in (overrides or {}).values():
        check_overrides(kv)
    check_run_options(certify, True, rate, 10)
    plan = BenchmarkPlan(ts, names, chosen, tuple((n, tuple(sorted((overrides or {}).get(n, {}).items())))
                                                   for n in names), certify=certify, rate=float(rate))
    validate_plan(plan)
    limit = float(timeout) if timeout is not None else ts.time_limit
    here = (jobs == 1 and timeout is None) if in_process is None else bool(in_process)
    executor = make_executor(1, None, None) if here else make_executor(int(jobs), None, limit)
    folder = Path(out) if out is not None else default_results() / "benchmark" / ts.name
    store = run_sweep(plan.jobs(), folder, executor, limit, quiet=quiet,
                      meta={"command": "benchmark (Python)", "set": ts.name, "time_limit": limit,
                            "solvers": list(names), "settings": list(chosen)}, keep_arrays=False)
    _, scored, refs, summary = write_benchmark_files(plan, store, limit, figure_format)
    return BenchmarkResult(summary, scored, refs, folder)
