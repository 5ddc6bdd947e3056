"""The Solver interface, the Solution every solver returns, settings objects and the registry.

A solver is one file in this package: a Settings dataclass (defaults = the paper's values where the
paper gives them; how files and --set override them: settings.py), and a Solver
subclass registered with @register that implements `_solve`. A solver file holds its algorithm
and nothing else: no plotting, no file I/O, no CLI. Every solve goes through one template,
Solver.solve: the settings check, the checks of the path and of rest (unposable), the timing,
then the solver's own `_solve`."""

import time
from abc import ABC, abstractmethod
from dataclasses import dataclass, field

import numpy as np

from ..errors import SolverNotFound
from ..problem.problem import stands_still, violated_at_rest
from ._ranges import settings_problem

STATUSES = ("optimal", "feasible", "infeasible", "failed", "uncertified")
# "uncertified": set by certified refinement (evaluation/certify.py), never by a solver: the
# profile holds the limits at its grid points but failed the check at the controller rate


@dataclass(frozen=True)
class Capabilities:
    """What a solver can represent exactly. A solver given a scenario outside its capabilities
    solves a documented conservative approximation and says so (Solution.exact = False)."""
    viscous_friction: bool
    speed_dependent_torque: bool
    grid: bool = False            # works on the N x M phase-plane grid (sd levels)


@dataclass
class Solution:
    solver: str
    s: np.ndarray
    sd: np.ndarray
    status: str                   # one of STATUSES
    reason: str = ""              # why it failed / is infeasible, with the s at fault
    build_time: float = 0.0       # set-up (compilation, tables) [s]
    solve_time: float = 0.0       # the solve itself [s]
    exact: bool = True            # solved the scenario itself (not a conservative approximation)
    extras: dict = field(default_factory=dict)

    @property
    def ok(self) -> bool:
        """A profile that holds the limits at its grid points (optimal, feasible, uncertified)."""
        return self.status in ("optimal", "feasible", "uncertified")

    @property
    def computation_time(self) -> float:
        return self.build_time + self.solve_time


def failed(solver, problem, status, reason, **kw) -> Solution:
    return Solution(solver=solver, s=problem.s.copy(), sd=np.full(problem.N, np.nan), status=status,
                    reason=reason, **kw)


def unposable(solver, problem, rest=True, mvc=None, **kw) -> Solution | None:
    """The check every solver makes first: a failed Solution where the path does not move (no
    finite speed limit: not a problem in s), with `rest` an infeasible one where the limits are
    violated even at sd = 0 (mvc < 0; `mvc` the solver's own, else the problem's), else None."""
    k = problem.standstill_point()
    if k is not None:
        return failed(solver, problem, "failed", stands_still(problem.s[k]), **kw)
    k = problem.infeasible_at_rest(mvc) if rest else None
    if k is not None:
        return failed(solver, problem, "infeasible", violated_at_rest(problem.s[k]), **kw)
    return None


def covering(sol: Solution, wall: float) -> Solution:
    """The solution with its computation time covering the whole `solve` call (wall seconds): what
    a solver did outside its own timers (a proof, a fallback) is added to its solve_time and
    reported as extras["untimed_time"], so no work of a solve goes uncounted."""
    rest = wall - sol.computation_time
    if rest > 0.0:
        sol.solve_time += rest
        sol.extras["untimed_time"] = rest
    return sol


@dataclass
class Settings:
    """Base of every solver's settings; `seed` is used by stochastic solvers only."""
    seed: int = 0                    # random stream of the stochastic solvers (the learners: xorshift64*); same seed,
                                     # same run


class Solver(ABC):
    name: str = ""
    summary: str = ""
    capabilities: Capabilities = Capabilities(False, False)
    Settings = Settings
    setting_choices: dict = {}     # text settings: the values each accepts (settings_problem)

    @classmethod
    def choices(cls) -> dict:
        return dict(cls.setting_choices)

    def __init__(self, settings=None):
        self.settings = settings if settings is not None else self.Settings()

    warm_startable: bool = False   # solve() takes warm=(s, sd), a profile on other points

    def warm_up(self, problem) -> None:
        """Load the compiled code of every path a timed solve takes (numba's disk cache), on a
        small problem (evaluation/run.warm_up): one solve, unless a solver's timed solve reaches
        code a small solve does not (the proof of _certificate.proven, say), which it then loads
        too."""
        self.solve(problem)

    checks_rest: bool = True       # the template proves infeasibility at rest on the MVC (False: the solver
                                   # finds it itself, without computing the MVC: reachability, toppra)

    def solve(self, problem, warm=None) -> Solution:
        """Solve the DiscreteProblem: the one template of every solver. Never raises for an
        infeasible or failed solve: returns a Solution with that status and the reason.
          1. the settings check (settings built in Python do not pass through make_settings):
             a failed Solution naming the first setting outside its valid values;
          2. `unposable`: failed where the path does not move; with checks_rest, infeasible where
             the limits are violated even at sd = 0, on the problem's MVC (problem.mvc: computed
             here, in the timed part, and then read by the solver as problem.mvc);
          3. the solver's own `_solve(problem)` (`_solve(problem, warm)` for a warm_startable
             solver: warm = (s, sd), a profile on other points to start from, e.g. the previous
             round of certified refinement);
          4. the timing: the checks count in build_time, and the computation time covers the
             whole call (covering)."""
        t0 = time.perf_counter()
        bad = settings_problem(type(self), self.settings)
        sol = failed(self.name, problem, "failed", bad) if bad else unposable(self.name, problem, self.checks_rest)
        if sol is None:
            t1 = time.perf_counter()
            sol = self._solve(problem, warm) if self.warm_startable else self._solve(problem)
            sol.build_time += t1 - t0
        return covering(sol, time.perf_counter() - t0)

    @abstractmethod
    def _solve(self, problem, warm=None) -> Solution:
        """The solver's own algorithm on a posed problem (Solver.solve has checked the settings, that
        the path moves and, with checks_rest, that rest is feasible: problem.mvc is then computed);
        its build_time and solve_time are its own timers, the template adds the checks' time."""


REGISTRY: dict[str, type] = {}
UNAVAILABLE: dict[str, str] = {}   # solver name -> why its module could not be imported (__init__.py)


def register(cls):
    if not cls.name:
        raise ValueError(f"{cls.__name__} has no name")
    REGISTRY[cls.name] = cls
    return cls


def solver_class(name: str) -> type:
    try:
        return REGISTRY[name]
    except KeyError:
        if name in UNAVAILABLE:
            raise SolverNotFound(f"solver {name!r} is not available here: {UNAVAILABLE[name]}") from None
        raise SolverNotFound(f"unknown solver {name!r}; registered solvers: {', '.join(sorted(REGISTRY))}") from None
