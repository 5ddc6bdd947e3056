"""NIGM, NI-like grid mode (paper section 4.4, 4.12; methods.md section 1).

Guarantees: a rest-to-rest profile on the N x M grid that holds every limit at the grid points,
neither the continuous nor the grid optimum (grid-dp is): status "feasible".

The passes of NI-like (ni_like.py) on sd levels i * delta with delta = max_k(velocity-limit sd) / M
(section 4.12); after each forward (backward) step sd is rounded DOWN to the nearest level. The
backward levels are made followable: from level B_k the level B_{k+1} (or the highest level below
it) lies inside the action range (21)-(22). The passes are `_nigm.nigm_kernel`, which the grid
learners' prior knowledge (section 5.1 step 3) runs too."""

import time
from dataclasses import dataclass

from ._levels import grid_delta
from ._nigm import FAILURES, nigm_kernel
from .base import Capabilities, Settings, Solution, Solver, failed, register


@dataclass
class NIGMSettings(Settings):
    levels: int = 2000               # M: sd levels i * delta, delta = max_k(velocity-limit sd) / M (section 4.12;
                                     # paper grids 500..2000)


@register
class NIGM(Solver):
    name = "nigm"
    summary = "paper 4.4: NI-like on the N x M grid, sd rounded down to grid levels"
    capabilities = Capabilities(viscous_friction=True, speed_dependent_torque=True, grid=True)
    Settings = NIGMSettings

    def _solve(self, problem) -> Solution:
        t0 = time.perf_counter()
        M = int(self.settings.levels)
        delta = grid_delta(problem, M)
        mvc = problem.mvc   # computed by the template's check of rest (Solver.solve), in build_time
        t1 = time.perf_counter()
        extras = {"levels": M, "delta": delta}
        L, B, kf, kind = nigm_kernel(problem.s, mvc, delta, M, problem.kernel_args)
        t2 = time.perf_counter()
        if kf >= 0:  # the grid and the greedy passes failed here; the problem may still be feasible
            return failed(self.name, problem, "failed", f"{FAILURES[kind]} at s = {problem.s[kf]:.6f} (grid M = {M})",
                          build_time=t1 - t0, solve_time=t2 - t1, extras=extras)
        extras.update(level_path=L, backward_levels=B)
        return Solution(self.name, problem.s.copy(), L * delta, "feasible", build_time=t1 - t0, solve_time=t2 - t1,
                        exact=True, extras=extras)
