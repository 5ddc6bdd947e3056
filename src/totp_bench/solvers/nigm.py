"""NIGM, NI-like grid mode (paper section 4.4, 4.12; methods.md section 1).

Guarantees: a rest-to-rest profile on the N x M grid that holds every limit at the grid points,
neither the continuous nor the grid optimum (grid-dp is): status "feasible".

The passes of NI-like (ni_like.py) on sd levels i * delta with delta = max_k(velocity-limit sd) / M
(section 4.12); after each forward (backward) step sd is rounded DOWN to the nearest level. The
backward levels are made followable: from level B_k the level B_{k+1} (or the highest level below
it) lies inside the action range (21)-(22)."""

import math
import time
from dataclasses import dataclass

import numpy as np
from numba import njit

from ..problem.bounds import segment_bounds
from ._levels import RANGE_TOL, grid_delta, level_floor
from ._phase import max_x_reaching
from .base import Capabilities, Settings, Solution, Solver, failed, register


@njit(cache=True)
def nigm_kernel(s, mvc, delta, levels, args):
    """Returns (levels of the profile, backward levels, k_fail, kind)."""
    N = s.size
    B = np.zeros(N, np.int64)
    for k in range(N - 2, -1, -1):
        if mvc[k] < 0:
            return B, B, k, 2
        dk = s[k + 1] - s[k]
        top = min(levels, level_floor(mvc[k], delta))
        xt = (B[k + 1] * delta) ** 2
        x = max_x_reaching(k, dk, xt, (top * delta) ** 2, args)
        if x < 0:
            return B, B, k, 2
        i = min(top, level_floor(math.sqrt(x), delta))
        while i >= 0:  # followable: a level <= B[k+1] inside the action range of (k, i)
            sd = i * delta
            lo, hi = segment_bounds(k, sd, dk, args)
            if lo <= hi:
                smin = math.sqrt(max(0.0, sd * sd + 2.0 * dk * lo))
                smax2 = sd * sd + 2.0 * dk * hi
                if smax2 >= 0.0:
                    j = min(B[k + 1], level_floor(math.sqrt(smax2), delta))
                    if j * delta >= smin * (1.0 - RANGE_TOL) and (j > 0 or k + 1 == N - 1):
                        break
            i -= 1
        if i < 0 or (i == 0 and k > 0):
            return B, B, k, 1
        B[k] = i
    L = np.zeros(N, np.int64)
    for k in range(N - 1):
        dk = s[k + 1] - s[k]
        sd = L[k] * delta
        lo, hi = segment_bounds(k, sd, dk, args)
        if lo > hi:
            return L, B, k, 2
        smax2 = sd * sd + 2.0 * dk * hi
        if smax2 < 0.0:
            return L, B, k, 3
        j = min(B[k + 1], level_floor(math.sqrt(smax2), delta))
        smin = math.sqrt(max(0.0, sd * sd + 2.0 * dk * lo))
        if j * delta < smin * (1.0 - RANGE_TOL):
            return L, B, k, 1
        if j == 0 and k + 1 < N - 1:
            return L, B, k, 3
        L[k + 1] = j
    return L, B, -1, 0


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
            why = {1: "no grid level is followable", 2: "no feasible grid state", 3: "the profile stalls at rest"}[kind]
            return failed(self.name, problem, "failed", f"{why} at s = {problem.s[kf]:.6f} (grid M = {M})",
                          build_time=t1 - t0, solve_time=t2 - t1, extras=extras)
        extras.update(level_path=L, backward_levels=B)
        return Solution(self.name, problem.s.copy(), L * delta, "feasible", build_time=t1 - t0, solve_time=t2 - t1,
                        exact=True, extras=extras)
