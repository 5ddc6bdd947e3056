"""The Solver interface, the Solution every solver returns, settings objects and the registry.

A solver is one file in this package: a Settings dataclass (defaults = the paper's values where the
paper gives them; how files and --set override them: settings.py), and a Solver
subclass registered with @register. A solver file holds its algorithm and nothing else: no
plotting, no file I/O, no CLI."""

from abc import ABC, abstractmethod
from dataclasses import dataclass, field

import numpy as np

from ..errors import SolverNotFound
from ..problem.problem import stands_still, violated_at_rest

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
        code a small solve does not (the proof of reachability.proven, say), which it then loads
        too."""
        self.solve(problem)

    @abstractmethod
    def solve(self, problem) -> Solution:
        """Solve the DiscreteProblem; never raise for an infeasible or failed solve: return a
        Solution with that status and the reason. A solver with warm_startable = True also
        accepts solve(problem, warm=(s, sd)): a profile (for example the previous round of
        certified refinement, on fewer points) to start from."""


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
