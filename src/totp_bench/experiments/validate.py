"""A sweep is checked whole before its first job: every scenario builds, every setting is known to
the solver it is given to and has a valid value (solvers.settings.RANGES, the solvers' choices), and
every grid fits (solvers.settings.grid_size_problem). Bad input is one TotpError (the CLI: one line,
exit 2), never a sweep of failed rows. The problems built here stay in jobs' per-process cache,
so an in-process sweep does not build them twice."""

from ..errors import TotpError
from ..solvers import make_settings, solver_class
from ..solvers.settings import grid_size_problem
from .jobs import problem_for

MAX_JOBS = 100_000   # runs in one sweep: each is a row of results.csv (about 2 kB), rewritten whole after every run


def check_job_count(count: int, what: str):
    """A sweep of `count` runs within MAX_JOBS, checked before its job list is built; `what` names
    the options that multiply (for the message)."""
    if count > MAX_JOBS:
        raise TotpError(f"{what}: {count:,} runs, above the bound {MAX_JOBS:,} runs per sweep "
                        "(each is a row of results.csv, rewritten after every run); use fewer values or --repeat")


def _scenario_text(job) -> str:
    pts = "527 (paper)" if job.points is None else job.points
    return (f"robot {job.robot}, path {job.path or '(default)'}, {job.discretisation} {pts} points, torque "
            f"{job.torque}, friction {job.friction}, scheme {job.scheme}")


def validate_jobs(jobs):
    """Raise TotpError at the first job that cannot run because of its input (module docstring)."""
    problems = {}
    for job in jobs:
        sc = job.scenario()
        key = (sc.robot, sc.path, sc.discretisation, sc.points, sc.torque, sc.friction, sc.scheme, tuple(sc.headroom),
               sc.model_set)
        if key not in problems:
            try:
                problems[key] = problem_for(job)
            except TotpError as exc:
                raise TotpError(f"{_scenario_text(job)}: {exc}") from None
        ov = job.settings_overrides()
        st = make_settings(job.solver, ov)          # SettingsError names the setting and the solver
        bad = grid_size_problem(problems[key].N, st.levels) if solver_class(job.solver).capabilities.grid else ""
        if bad:
            raise TotpError(f"solver {job.solver}: {bad}")
