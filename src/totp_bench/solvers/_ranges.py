"""The valid values of every numeric setting (RANGES; text settings: each solver's
setting_choices), the size bound of a grid, and the settings check every solve starts with
(settings_problem, in Solver.solve): one table, read by settings files, --set, sweeps and the solvers themselves."""

import dataclasses
import math

MAX_LEVELS = 100_000          # M; the grid MDP holds about 32 B per (point, level): see MAX_GRID_CELLS
MAX_GRID_CELLS = 50_000_000   # N x (M + 1) of a grid solver: about 1.6 GB of states and values
MAX_EPISODES = 50_000_000     # the learning curve holds 16 B per episode: 0.8 GB
RANGES = {   # numeric settings: finite, within [low, high]
    "seed": (0, 2**32 - 1), "levels": (2, MAX_LEVELS), "max_episodes": (1, MAX_EPISODES),
    "patience": (0, MAX_EPISODES), "epsilon": (0.0, 1.0), "alpha": (0.0, 1.0), "gamma": (0.0, 1.0),
    "rho": (0.0, 1.0), "mu": (0.0, 1e6), "prior_reward": (0.0, 1e9), "prior_penalty": (0.0, 1e9),
    "prior_levels": (0, MAX_LEVELS),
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
