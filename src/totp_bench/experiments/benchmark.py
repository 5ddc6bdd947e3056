"""The runs of `totp-bench benchmark SET`: every instance of the set x solver x settings, as sweep
jobs (jobs.Job), plus the reference runs that give every instance its reference T.

- Settings are qpbenchmark's (benchmark_settings.toml): `default` is each solver's defaults; the
  others set the solver's accuracy settings. A solver with no accuracy setting runs once, its run
  shared by every settings (the same job key).
- The reference of an instance is reachability at its default settings (an exact solver with a
  certificate of optimality): it is always run, whether or not reachability is among the solvers
  scored, and counts as proven only where its status is `optimal` (scoring.py).
- A grid solver gets the instance's M (`levels`); the other solvers ignore it (one run per N, not
  one per M)."""

import dataclasses
import functools
import importlib.resources
import tomllib
from dataclasses import dataclass

from ..errors import TotpError
from ..solvers import REGISTRY, solver_class
from .jobs import Job, is_learner
from .testset import TestSet

REFERENCE_SOLVER = "reachability"
SOLVER_ALIASES = ("all", "non-learners", "learners")


@functools.cache
def settings_profiles() -> dict:
    """{settings name: {solver: {key: value}}} (benchmark_settings.toml, package data; read once:
    every job of a plan looks its settings up here). Callers copy what they change."""
    text = (importlib.resources.files(__package__) / "benchmark_settings.toml").read_text(encoding="utf-8")
    return tomllib.loads(text)


def choose_solvers(text: str | None, test_set: TestSet) -> tuple:
    """The solvers to score: the set's own list (else every registered solver) narrowed by `text`,
    a comma-separated list of names or one of SOLVER_ALIASES (None: all)."""
    meant = list(test_set.solvers) if test_set.solvers else sorted(REGISTRY)
    if text is None or text.strip() == "all":
        return tuple(meant)
    if text.strip() in ("non-learners", "learners"):
        want = text.strip() == "learners"
        chosen = tuple(n for n in meant if is_learner(n) == want)
        if not chosen:
            raise TotpError(f"--solvers {text.strip()}: none of the set's solvers ({', '.join(meant)}) is one")
        return chosen
    names = [t.strip() for t in text.split(",") if t.strip()]
    if not names:
        raise TotpError(f"--solvers {text!r}: name at least one solver, or one of {', '.join(SOLVER_ALIASES)}")
    for n in names:
        solver_class(n)   # an unknown name: one line listing the registered ones
    return tuple(dict.fromkeys(names))


def check_overrides(overrides: dict):
    """--set keys a benchmark refuses: an instance fixes M (levels) and the seed."""
    for bad in ("seed", "levels"):
        if bad in overrides:
            raise TotpError(f"--set {bad}=...: a benchmark instance fixes {'M' if bad == 'levels' else 'the seed'}; "
                            "drop it (or write another set)")


def choose_settings(text: str | None) -> tuple:
    profiles = settings_profiles()
    names = ["default"] if text is None else [t.strip() for t in text.split(",") if t.strip()]
    bad = [n for n in names if n not in profiles]
    if bad or not names:
        raise TotpError(f"--settings {text!r}: use a comma-separated list of {', '.join(profiles)}")
    return tuple(dict.fromkeys(names))


@dataclass(frozen=True)
class Run:
    """One scored cell of the benchmark: (instance, settings, solver) and the job that runs it."""
    instance: object          # testset.Instance
    settings: str
    solver: str
    job: Job


@dataclass(frozen=True)
class BenchmarkPlan:
    test_set: TestSet
    solvers: tuple
    settings: tuple = ("default",)
    overrides: tuple = ()          # (solver, ((key, value), ...)) of --set, over the settings profile
    certify: float | None = None   # with --certify TOL: executable = certified (else the check at `rate`)
    rate: float = 1000.0
    execute: tuple = ()            # the closed-loop execution of every run (Job.execute); () none

    def job(self, inst, solver: str, settings: str) -> Job:
        profile = dict(settings_profiles()[settings].get(solver, {}))
        profile.update(dict(self.overrides).get(solver, ()))
        grid = solver_class(solver).capabilities.grid
        return Job(solver, robot=inst.robot, path=inst.path, torque=inst.torque, friction=inst.friction,
                   discretisation=inst.discretisation, points=inst.points,
                   levels=inst.levels if grid else None, overrides=tuple(sorted(profile.items())),
                   tag=f"{self.test_set.name}/{inst.name}", scheme=inst.scheme, certify=self.certify,
                   rate=self.rate, headroom=tuple(inst.headroom), execute=tuple(self.execute))

    def runs(self) -> list:
        return [Run(inst, st, name, self.job(inst, name, st))
                for st in self.settings for inst in self.test_set.instances for name in self.solvers]

    def reference_job(self, inst) -> Job:
        """The reference run of an instance: reachability at default settings (no --set), one solve
        (no certification), no execution."""
        return dataclasses.replace(self.job(inst, REFERENCE_SOLVER, "default"), overrides=(), certify=None, execute=())

    def jobs(self) -> list:
        """Every job of the benchmark, each once: the scored runs, then the reference runs not among them."""
        out = {}
        for r in self.runs():
            out.setdefault(r.job.key(), r.job)
        for inst in self.test_set.instances:
            j = self.reference_job(inst)
            out.setdefault(j.key(), j)
        return list(out.values())


def validate_plan(plan: BenchmarkPlan):
    """Every instance builds and every setting is valid, before the first run; an instance that does
    not is one TotpError naming the set file and the instance."""
    from ..errors import one_line
    from .validate import validate_jobs
    by_tag = {}
    for j in plan.jobs():
        by_tag.setdefault(j.tag, []).append(j)
    for inst in plan.test_set.instances:
        try:
            validate_jobs(by_tag.get(f"{plan.test_set.name}/{inst.name}", []))
        except TotpError as exc:
            raise TotpError(f"{plan.test_set.source}: instance {inst.name!r}: {one_line(exc)}") from None


def score_results(plan: BenchmarkPlan, frame, time_limit: float):
    """(scored runs, references, summary) of a benchmark's results.csv frame (scoring.py)."""
    from . import scoring
    table = scoring.run_table(plan.runs(), frame)
    refs = scoring.references(table, frame, {i.name: plan.reference_job(i) for i in plan.test_set.instances})
    scored = scoring.score(table, refs, time_limit, certify=plan.certify is not None)
    return scored, refs, scoring.summary(scored)
