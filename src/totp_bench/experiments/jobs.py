"""One job = one (solver, scenario, grid, seed, settings) run, and the function that runs it.

`run_job` is what every executor calls (in this process, in an isolated child process, or on a
Dask worker): it builds (or reuses) the problem, solves, checks, and returns the result row plus
the arrays the figures need. It never raises for a solver failure: that becomes a failed row."""

import dataclasses
import functools
import hashlib
import json
import time
from dataclasses import dataclass

import numpy as np

from ..caches import Cache
from ..evaluation.run import run
from ..problem.scenario import PAPER_POINTS, Scenario, build
from ..provenance import versions
from ..solvers import make_settings, make_solver, solver_class

PROBLEMS = Cache("problems", "the DiscreteProblem of one scenario (its IK: 0.2 s at N = 527)",
                 "the process (a sweep's worker); never in a computation time: a problem is given to a solver", 16)
_LATER_FIELDS = ("scheme", "certify", "rate", "max_rounds", "headroom", "model_set", "execute")


@dataclass(frozen=True)
class Job:
    solver: str
    robot: str = "gsk_rb03a1"
    path: str | None = None
    torque: str = "speed-dependent"
    friction: str = "full"
    discretisation: str = "selective"
    points: int | None = None
    levels: int | None = None
    seed: int | None = None
    overrides: tuple = ()      # sorted (key, value) pairs of solver settings
    tag: str = ""              # the experiment it belongs to (table1, compare, ...)
    scheme: str = "collocation"        # constraint scheme
    certify: float | None = None       # certified refinement tolerance [%] (None: one solve)
    rate: float = 1000.0               # controller rate of the check [Hz]
    max_rounds: int = 10               # certified refinement: solves at most
    headroom: tuple = (0.0, 0.0)       # (torque, speed) fractions the planning limits are lowered by
    model_set: str | None = None       # plan robustly on every plant of this model set
    execute: tuple = ()                # sorted (key, value) pairs: the closed-loop execution after the solve (the
                                       # ExecutionSettings fields given and "plants", the plant set or None); () none

    def scenario(self) -> Scenario:
        return Scenario(robot=self.robot, path=self.path, torque=self.torque, friction=self.friction,
                        discretisation=self.discretisation, points=self.points, scheme=self.scheme,
                        headroom=tuple(self.headroom), model_set=self.model_set)

    def settings_overrides(self) -> dict:
        ov = dict(self.overrides)
        fields = {f.name for f in dataclasses.fields(solver_class(self.solver).Settings)}
        if self.levels is not None and "levels" in fields:
            ov["levels"] = self.levels
        if self.seed is not None and "seed" in fields:
            ov["seed"] = self.seed
        return ov

    def key(self) -> str:
        """Stable identity of the run: resumed sweeps skip keys already in the results."""
        d = dataclasses.asdict(self)
        for f in dataclasses.fields(self):  # fields added later count only when set: old keys stay valid
            if f.name in _LATER_FIELDS and d[f.name] == f.default:
                del d[f.name]
        doc = json.dumps(d, sort_keys=True, default=str)
        return hashlib.sha1(doc.encode()).hexdigest()[:16]

    def describe(self) -> dict:
        d = dataclasses.asdict(self)
        d["overrides"] = json.dumps(dict(self.overrides), sort_keys=True)
        return d


_BASE = 7   # the fields of problem_key before torque, friction and scheme (a sibling's variant() makes the others)


def problem_key(job: Job) -> tuple:
    """The key of a job's problem in PROBLEMS: jobs with one key solve the same DiscreteProblem."""
    sc = job.scenario()
    return (sc.robot, sc.path, sc.discretisation, sc.points, sc.unscaled, tuple(sc.headroom), sc.model_set,
            sc.torque, sc.friction, sc.scheme)


def problem_for(job: Job):
    """The job's problem: from PROBLEMS, else a variant of a sibling there (the same points, other
    limits or scheme), else built (and kept in PROBLEMS)."""
    sc = job.scenario()
    full_key = problem_key(job)
    base_key = full_key[:_BASE]

    def make():
        sibling = next((PROBLEMS.peek(k) for k in PROBLEMS.keys() if k[:_BASE] == base_key), None)
        return sibling.variant(sc.torque, sc.friction, sc.scheme) if sibling is not None else build(sc)
    return PROBLEMS.get(full_key, make)[0]


def has_problem(key: tuple) -> bool:
    return key in PROBLEMS


def give_problem(key: tuple, problem):
    """Keep `problem` as the problem of the jobs of `key` (problem_key) in this process: a sweep's
    worker is handed the problems its parent built (executors.LocalPool) instead of building them."""
    PROBLEMS.get(key, lambda: problem)


# --- the order of a parallel sweep: the long jobs first ------------------------------------------
# Warm computation time [s] of each solver on the reference case (527 selective points, grid solvers
# at M = 2000, default settings), from results/fresh/fresh.csv: an order of magnitude to schedule by
# (longest first), not a prediction. A solver not listed counts as 1 s (a learner as 10 s).
REFERENCE_SECONDS = {"iql": 32.0, "q-learning": 3.8, "iavrl": 3.4, "iavrl-plus": 1.7, "casadi": 1.3, "scp": 0.54,
                     "socp": 0.24, "toppra": 0.09, "grid-dp": 0.06, "nigm": 0.006, "ni-like": 0.006,
                     "reachability": 0.005}
REFERENCE_LEVELS, REFERENCE_EPISODES = 2000, 500_000
JOB_SECONDS = 0.1   # what every job costs besides its solve (the check at 1 kHz, the row)


def is_learner(name: str) -> bool:
    from ..solvers._learn import GridLearner
    try:
        return issubclass(solver_class(name), GridLearner)
    except Exception:  # noqa: BLE001 - an unknown solver: its job fails at once
        return False


def estimated_seconds(job: Job, settings=None) -> float:
    """A rough estimate of a job's run time, for scheduling only: the solver's REFERENCE_SECONDS
    scaled by N / 527, for grid solvers by M / 2000 too and for learners by max_episodes / 500,000;
    3x with certified refinement (several solves), 2x on a model set (robust), +0.5 s with an
    execution. `settings`: the job's solver settings (else made from the job: its settings file and
    overrides)."""
    try:
        cls = solver_class(job.solver)
        st = settings if settings is not None else make_settings(job.solver, job.settings_overrides())
    except Exception:  # noqa: BLE001 - unknown solver or bad settings: the job fails at once
        return 0.0
    learner = is_learner(job.solver)
    base = REFERENCE_SECONDS.get(job.solver, 10.0 if learner else 1.0)
    scale = (job.points if job.points is not None else PAPER_POINTS) / PAPER_POINTS
    if cls.capabilities.grid:
        scale *= float(getattr(st, "levels", REFERENCE_LEVELS)) / REFERENCE_LEVELS
    if learner:
        scale *= float(getattr(st, "max_episodes", REFERENCE_EPISODES)) / REFERENCE_EPISODES
    if job.certify is not None:
        scale *= 3.0
    if job.model_set:
        scale *= 2.0
    return JOB_SECONDS + base * scale + (0.5 if job.execute else 0.0)


def by_cost(jobs) -> list:
    """The jobs in the order a parallel sweep runs them: the learners first (the longest runs and the
    least predictable), then the longest estimated first (estimated_seconds); equal ones as given."""
    memo = {}

    def cost(job):
        k = (job.solver, job.overrides, job.levels, job.seed)
        if k not in memo:
            try:
                memo[k] = make_settings(job.solver, job.settings_overrides())
            except Exception:  # noqa: BLE001 - fails when it runs
                memo[k] = None
        st = memo[k]
        return (not is_learner(job.solver), -estimated_seconds(job, st) if st is not None else 0.0)
    return sorted(jobs, key=cost)


def failed_row(job: Job, reason: str, elapsed: float = float("nan")) -> dict:
    sc = job.scenario()
    row = {"solver": job.solver, "robot": job.robot, "path": job.path or "(default)", "torque": job.torque,
           "friction": job.friction, "discretisation": job.discretisation,
           "points": sc.points if sc.points is not None else PAPER_POINTS,
           "grid_m": job.levels if job.levels is not None else "",
           "seed": job.seed if job.seed is not None else "", "status": "failed", "reason": reason,
           "scheme": job.scheme, "certify_tolerance_pct": job.certify if job.certify is not None else "",
           "computation_time": elapsed}
    return {**row, **_meta(job, {})}


def _meta(job: Job, settings: dict) -> dict:
    return {"key": job.key(), "tag": job.tag, "job": json.dumps(job.describe(), sort_keys=True, default=str),
            "settings": json.dumps(settings, sort_keys=True, default=str),
            "versions": _versions(),
            "finished_utc": time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime())}


@functools.cache
def _versions() -> str:
    """The versions column (provenance.versions, 10-15 ms a call): once per process."""
    return json.dumps(versions(), sort_keys=True)


def change_points(episode, ret):
    """The learning curve (return of each exploitation) as its change points: the first point of
    every run of equal returns, and the last point. Drawn as a step curve (where="post") it is the
    full curve; the profiles of a sweep keep 2-5x fewer points."""
    episode, ret = np.asarray(episode), np.asarray(ret)
    if ret.size < 3:
        return episode, ret
    keep = np.concatenate([[True], ret[1:] != ret[:-1]])
    keep[-1] = True
    return episode[keep], ret[keep]


def execution_columns(job: Job, res) -> dict:
    """The execution columns of a job's row (Job.execute; execution/on_plants.py). Never raises: an
    execution that cannot run (no trajectory, a plant set that no longer loads, too few sub-steps)
    leaves the figures blank and says why in exec_reason; a plant that fails is named there and the
    other plants' figures are kept."""
    from ..errors import TotpError
    from ..execution import ExecutionSettings, execute_on_plants, reference_as_written
    from ..execution.on_plants import blank_columns
    if not (res.solution.ok and res.check is not None and res.check.controller is not None):
        return blank_columns(f"not run: no trajectory (status {res.solution.status})")
    try:
        opts = dict(job.execute)
        plants = opts.pop("plants", None)
        ref = reference_as_written(res.check.controller, res.problem.n)
        exset = execute_on_plants(ref, res.problem.robot, res.problem.path, plants, ExecutionSettings(**opts),
                                  errors="record")
        return exset.columns()
    except TotpError as exc:
        return blank_columns(f"not run: {exc}")
    except Exception as exc:  # noqa: BLE001 - an execution bug must not end a sweep
        return blank_columns(f"not run: {type(exc).__name__}: {exc}")


def run_job(job: Job, check: bool = True):
    """Returns (row, arrays). Arrays: s, sd, mvc, and the learning curve where there is one."""
    t0 = time.perf_counter()
    try:
        problem = problem_for(job)
        solver = make_solver(job.solver, job.settings_overrides())
    except Exception as exc:  # bad scenario or settings: a failed row, the sweep goes on
        return failed_row(job, f"{type(exc).__name__}: {exc}", time.perf_counter() - t0), {}
    res = run(problem, solver, check=check, rate=job.rate, certify=job.certify, max_rounds=job.max_rounds,
              keep_samples=bool(job.execute))
    row = {**res.row, **_meta(job, res.settings)}
    if job.execute:
        row.update(execution_columns(job, res))
    arrays = {"s": res.solution.s, "sd": res.solution.sd}
    try:
        arrays["mvc"] = res.problem.mvc   # the refined problem's, when certification added points
    except Exception:  # noqa: BLE001 - the MVC is for figures only
        pass
    curve = res.solution.extras.get("learning_curve")
    if curve is not None:
        arrays["curve_episode"], arrays["curve_return"] = change_points(curve[0], curve[1])
    return row, arrays
