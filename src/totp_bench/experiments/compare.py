"""The job grid of `totp-bench compare`: every solver x scheme x torque mode x friction mode x N
x M (grid solvers only; the others run once per N) x seed 0..repeat-1, in that order, each run
given the solver settings it has of those asked for."""

import dataclasses
from dataclasses import dataclass

from ..solvers import REGISTRY, solver_class
from .jobs import Job


def split_settings(names, sets: dict):
    """(per_solver, unused): each solver's sorted (key, value) pairs of the settings in `sets`
    that it has, and the sorted keys that no solver named has."""
    per_solver = {}
    for name in names:
        fields = {f.name for f in dataclasses.fields(solver_class(name).Settings)}
        per_solver[name] = tuple(sorted((k, v) for k, v in sets.items() if k in fields))
    unused = sorted(set(sets) - {k for ov in per_solver.values() for k, _ in ov})
    return per_solver, unused


def grid_axes(grids, points, levels, selective: bool):
    """(N list, M list, discretisation). `grids`: (N, M) pairs (selective N; the M are their
    distinct values, sorted), else the N and M given (None: not given). Selective when asked, with
    grids, or when no N is given; else uniform."""
    if grids:
        return [g[0] for g in grids], sorted({g[1] for g in grids}), "selective"
    disc = "selective" if (selective or points is None) else "uniform"
    return ([None] if points is None else list(points)), ([None] if levels is None else list(levels)), disc


@dataclass(frozen=True)
class CompareGrid:
    """The axes of one comparison and the settings common to its runs."""
    solvers: tuple            # solver names, in order
    overrides: dict           # solver name -> its (key, value) settings (split_settings)
    schemes: tuple
    torques: tuple
    frictions: tuple
    points: tuple             # N (None: the paper's 527)
    levels: tuple             # M of the grid solvers (None: their default)
    discretisation: str
    repeat: int
    robot: str = "gsk_rb03a1"
    path: str | None = None
    certify: float | None = None
    rate: float = 1000.0
    max_rounds: int = 10
    headroom: tuple = (0.0, 0.0)     # (torque, speed) fractions the planning limits are lowered by
    model_set: str | None = None     # plan on every plant of this model set too
    execute: tuple = ()              # the closed-loop execution of every run (Job.execute), () : none

    def _levels_of(self, name):
        return self.levels if REGISTRY[name].capabilities.grid else (None,)

    def count(self) -> int:
        """The number of runs, without building them."""
        per_point = sum(len(self._levels_of(name)) for name in self.solvers)
        return (len(self.schemes) * len(self.torques) * len(self.frictions) * len(self.points) * per_point
                * self.repeat)

    def jobs(self) -> list:
        return [Job(name, robot=self.robot, path=self.path, torque=torque, friction=friction,
                    discretisation=self.discretisation, points=pts, levels=M, seed=r,
                    overrides=self.overrides[name], tag="compare", scheme=scheme, certify=self.certify,
                    rate=self.rate, max_rounds=self.max_rounds, headroom=tuple(self.headroom),
                    model_set=self.model_set, execute=tuple(self.execute))
                for name in self.solvers for scheme in self.schemes for torque in self.torques
                for friction in self.frictions for pts in self.points for M in self._levels_of(name)
                for r in range(self.repeat)]
