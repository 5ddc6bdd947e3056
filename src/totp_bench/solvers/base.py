"""The Solver interface, the Solution every solver returns, settings objects and the registry.

A solver is one file in this package: a Settings dataclass (defaults = the paper's values where the
paper gives them, overridable by `solvers/<name>.toml` and `--set key=value`), and a Solver
subclass registered with @register. A solver file holds its algorithm and nothing else: no
plotting, no file I/O, no CLI."""

import dataclasses
import math
import tomllib
from abc import ABC, abstractmethod
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ..errors import SettingsError, SolverNotFound
from ..locations import solvers_dir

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

    @property
    def sdd(self) -> np.ndarray:
        """u_k of the segment that starts at s_k (collocation: x_{k+1} = x_k + 2 Delta_k u_k)."""
        return np.diff(self.sd**2) / (2.0 * np.diff(self.s))


def failed(solver, problem, status, reason, **kw) -> Solution:
    return Solution(solver=solver, s=problem.s.copy(), sd=np.full(problem.N, np.nan), status=status,
                    reason=reason, **kw)


@dataclass
class Settings:
    """Base of every solver's settings; `seed` is used by stochastic solvers only."""
    seed: int = 0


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

    def exact_for(self, problem) -> bool:
        """Whether this solver represents `problem` exactly."""
        if problem.friction == "full" and np.any(problem.f != 0) and not self.capabilities.viscous_friction:
            return False
        if problem.torque != "constant" and not self.capabilities.speed_dependent_torque:
            return False
        return True

    warm_startable: bool = False   # solve() takes warm=(s, sd), a profile on other points

    @abstractmethod
    def solve(self, problem) -> Solution:
        """Solve the DiscreteProblem; never raise for an infeasible or failed solve: return a
        Solution with that status and the reason. A solver with warm_startable = True also
        accepts solve(problem, warm=(s, sd)): a profile (for example the previous round of
        certified refinement, on fewer points) to start from."""


REGISTRY: dict[str, type] = {}


def register(cls):
    if not cls.name:
        raise ValueError(f"{cls.__name__} has no name")
    REGISTRY[cls.name] = cls
    return cls


def solver_class(name: str) -> type:
    try:
        return REGISTRY[name]
    except KeyError:
        raise SolverNotFound(f"unknown solver {name!r}; registered solvers: {', '.join(sorted(REGISTRY))}") from None


# --- valid values of the settings: one table, used by make_settings (the settings files and --set)
# and by the solvers' own checks (settings_problem) ---------------------------------------------
MAX_LEVELS = 100_000          # M; the grid MDP holds about 32 B per (point, level): see MAX_GRID_CELLS
MAX_GRID_CELLS = 50_000_000   # N x (M + 1) of a grid solver: about 1.6 GB of states and values
MAX_EPISODES = 50_000_000     # the learning curve holds 16 B per episode: 0.8 GB
RANGES = {   # numeric settings: finite, within [low, high]
    "seed": (0, 2**32 - 1), "levels": (2, MAX_LEVELS), "max_episodes": (1, MAX_EPISODES),
    "patience": (0, MAX_EPISODES), "epsilon": (0.0, 1.0), "alpha": (0.0, 1.0), "gamma": (0.0, 1.0),
    "rho": (0.0, 1.0), "mu": (0.0, 1e6), "prior_reward": (0.0, 1e9), "prior_penalty": (0.0, 1e9),
    "tol": (1e-16, 1.0), "opt_tol": (0.0, 1.0), "max_walk": (1, 100_000), "passes": (1, 100),
    "clarabel_tol": (1e-16, 1.0), "clarabel_max_iter": (1, 100_000), "feas_tol": (0.0, 1.0),
    "constr_viol_tol": (1e-16, 1.0), "max_iter": (1, 100_000), "rel_tol": (0.0, 1.0),
    "tangent_floor": (0.0, 1.0),
}


def grid_size_problem(points: int, levels) -> str:
    """A grid of `points` x (`levels` + 1) cells above MAX_GRID_CELLS, as text; "" if it fits."""
    if levels is None or points * (levels + 1) <= MAX_GRID_CELLS:
        return ""
    cells = points * (levels + 1)
    return (f"{points} points x {levels} levels: {cells:,} grid cells, above the bound {MAX_GRID_CELLS:,} "
            f"(about 32 B each: {32 * cells / 1e9:.1f} GB); use fewer points or levels")


def settings_problem(solver_cls, st) -> str:
    """The first setting of `st` outside its valid values (RANGES, the solver's choices), as text
    naming it; "" if none."""
    choices = solver_cls.choices()
    for f in dataclasses.fields(st):
        v = getattr(st, f.name)
        if f.name in choices and v not in choices[f.name]:
            return f"setting {f.name} = {v!r}: use one of {', '.join(map(str, choices[f.name]))}"
        if isinstance(v, bool) or not isinstance(v, (int, float)):
            continue
        if not math.isfinite(v):
            return f"setting {f.name} = {v!r}: must be a finite number"
        lo, hi = RANGES.get(f.name, (-math.inf, math.inf))
        if not lo <= v <= hi:
            return f"setting {f.name} = {v!r}: must lie in [{lo:g}, {hi:g}]"
    return ""


# --- settings: defaults <- solvers/<name>.toml <- --set key=value ------------------------
def _coerce(value, typ, where):
    try:
        if typ is bool:
            if isinstance(value, bool):
                return value
            if isinstance(value, str) and value.lower() in ("true", "yes", "1", "on"):
                return True
            if isinstance(value, str) and value.lower() in ("false", "no", "0", "off"):
                return False
            raise ValueError(value)
        if typ is int:
            if isinstance(value, bool):
                raise ValueError(value)
            if isinstance(value, float) and not value.is_integer():
                raise ValueError(value)
            if isinstance(value, str):
                f = float(value)
                if not f.is_integer():
                    raise ValueError(value)
                return int(f)
            return int(value)
        if typ is float:
            if isinstance(value, bool):
                raise ValueError(value)
            return float(value)
        if typ is str:
            return str(value)
    except (TypeError, ValueError):
        raise SettingsError(f"{where}: expected {typ.__name__}, got {value!r}") from None
    return value


def make_settings(name: str, overrides: dict | None = None, settings_file: Path | None = None):
    """Settings of solver `name`: its dataclass defaults, then the file solvers/<name>.toml (if
    present), then overrides (strings from --set or typed values)."""
    cls = solver_class(name).Settings
    types = {f.name: f.type if isinstance(f.type, type) else eval(f.type) for f in dataclasses.fields(cls)}
    values = {}
    path = settings_file or (solvers_dir() / f"{name}.toml")
    if path.is_file():
        try:
            with open(path, "rb") as fh:
                doc = tomllib.load(fh)
        except (tomllib.TOMLDecodeError, UnicodeDecodeError) as exc:
            raise SettingsError(f"{path}: not valid TOML ({exc})") from None
        except OSError as exc:
            raise SettingsError(f"{path}: cannot be read ({exc.strerror})") from None
        doc = doc.get("settings", doc)
        for key, val in doc.items():
            if key not in types:
                raise SettingsError(f"{path}: unknown setting '{key}' for solver {name} (known: {', '.join(types)})")
            values[key] = _coerce(val, types[key], f"{path}: setting '{key}'")
    where = {key: f"{path}: setting '{key}'" for key in values}
    for key, val in (overrides or {}).items():
        if key not in types:
            raise SettingsError(f"--set {key}=...: unknown setting for solver {name} (known: {', '.join(types)})")
        values[key] = _coerce(val, types[key], f"--set {key}")
        where[key] = f"{key}={val} (--set or its own option)"
    st = cls(**values)
    bad = settings_problem(solver_class(name), st)
    if bad:
        key = bad.split()[1]
        raise SettingsError(f"{where.get(key, f'solver {name} default')} (solver {name}): {bad}")
    return st


def make_solver(name: str, overrides: dict | None = None) -> Solver:
    return solver_class(name)(make_settings(name, overrides))
