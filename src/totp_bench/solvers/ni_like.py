"""NI-like and NIGM (paper section 4.4; methods.md section 1).

Guarantees. NI-like: a rest-to-rest profile that holds every limit at the grid points (both ends
of every segment under interpolation), not the optimum where the greedy condition fails (it does
not test it: status "feasible"). NIGM: the same on the N x M grid, neither the continuous nor
the grid optimum (grid-dp is): status "feasible".

NI-like, our reading of the paper's reference [29] (not public): numerical integration with the
uniform-acceleration model (17)-(18) on the discretised path. (1) the maximum velocity curve per
point; (2) a backward pass with maximum deceleration from (1, 0) and from every MVC point (the
discrete switch points: wherever the forward curve would meet the MVC it must already be braking
along the curve integrated backward from there), kept below the MVC; (3) a forward pass with
maximum acceleration from (0, 0) that never rises above that backward envelope. The profile is the
lower envelope of the two. Unlike the explicit step of (21)-(22), the backward step solves the
collocation condition x_k + 2 Delta_k u_lo(k, sd_k) <= x_{k+1} for x_k (bisection), so the
constraints hold exactly at (s_k, sd_k, u_k), the same model every other solver uses.

NIGM (NI-like grid mode): the same on the N x M grid, sd levels i * delta with
delta = max_k(velocity-limit sd) / M (section 4.12); after each forward (backward) step sd is
rounded DOWN to the nearest level. The backward levels are made followable: from level B_k the
level B_{k+1} (or the highest level below it) lies inside the action range (21)-(22)."""

import math
from dataclasses import dataclass

import numpy as np
from numba import njit

from ..problem.bounds import segment_bounds
from ._phase import backward_envelope, forward_under, max_x_reaching
from .base import Capabilities, Settings, Solution, Solver, failed, register

_FORWARD_FAIL = {1: "the maximum deceleration cannot follow the braking curve (greedy condition fails)",
                 2: "the forward pass reaches an infeasible state", 3: "the profile would stand still"}


@dataclass
class NILikeSettings(Settings):
    pass


@register
class NILike(Solver):
    name = "ni-like"
    summary = "paper 4.4 / ref [29]: forward max-acceleration, backward max-deceleration from the end and the MVC"
    capabilities = Capabilities(viscous_friction=True, speed_dependent_torque=True)
    Settings = NILikeSettings

    def solve(self, problem) -> Solution:
        import time
        t0 = time.perf_counter()
        args = problem.kernel_args
        mvc = problem.compute_mvc()
        t1 = time.perf_counter()
        k_rest = int(np.argmax(mvc < 0)) if np.any(mvc < 0) else None
        if k_rest is not None:
            return failed(self.name, problem, "infeasible", f"the limits are violated even at rest at s = {problem.s[k_rest]:.6f}",
                          build_time=t1 - t0)
        B, kb = backward_envelope(problem.s, mvc, args)
        if kb >= 0:  # the bisection assumes interval-shaped sets: a failure of the method, not a proof
            return failed(self.name, problem, "failed", f"no state found that can brake towards the end at s = {problem.s[kb]:.6f}",
                          build_time=t1 - t0, solve_time=time.perf_counter() - t1)
        x, kf, kind = forward_under(problem.s, B, args)
        t2 = time.perf_counter()
        if kf >= 0:  # only a point infeasible at rest (above) proves the problem infeasible
            return failed(self.name, problem, "failed", f"{_FORWARD_FAIL[kind]} at s = {problem.s[kf]:.6f}",
                          build_time=t1 - t0, solve_time=t2 - t1)
        # "feasible", not "optimal": the greedy passes are optimal only where x + 2 Delta u_hi(x) is
        # nondecreasing, which NI-like does not check (reachability does)
        return Solution(self.name, problem.s.copy(), np.sqrt(x), "feasible", build_time=t1 - t0, solve_time=t2 - t1,
                        exact=True, extras={"mvc": mvc, "backward": np.sqrt(B)})


# ----------------------------------------------------------------------------------------
LEVEL_TOL = 1e-9      # level_floor: v / delta within 1e-9 of a level counts as that level
RANGE_TOL = 1e-12     # relative slack on sd_min in the followability test


@njit(cache=True, inline="always")
def level_floor(v, delta):
    """Highest grid level j with j * delta <= v (up to LEVEL_TOL): NIGM's rounding down."""
    return int(math.floor(v / delta + LEVEL_TOL))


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


def grid_delta(problem, levels: int) -> float:
    """Level spacing of the N x M grid (section 4.12): max_k(velocity-limit sd) / M."""
    sdv = problem.sd_velocity_limit
    return float(np.max(sdv[np.isfinite(sdv)])) / levels


@dataclass
class NIGMSettings(Settings):
    levels: int = 2000     # M, sd levels of the grid (the paper's grids: 500, 1000, 1500, 2000)


@register
class NIGM(Solver):
    name = "nigm"
    summary = "paper 4.4: NI-like on the N x M grid, sd rounded down to grid levels"
    capabilities = Capabilities(viscous_friction=True, speed_dependent_torque=True, grid=True)
    Settings = NIGMSettings

    def solve(self, problem) -> Solution:
        import time
        t0 = time.perf_counter()
        M = int(self.settings.levels)
        if M < 2:
            return failed(self.name, problem, "failed", f"levels must be >= 2, got {M}")
        delta = grid_delta(problem, M)
        mvc = problem.compute_mvc()
        t1 = time.perf_counter()
        extras = {"levels": M, "delta": delta}
        if np.any(mvc < 0):
            k = int(np.argmax(mvc < 0))
            return failed(self.name, problem, "infeasible", f"the limits are violated even at rest at s = {problem.s[k]:.6f}",
                          build_time=t1 - t0, extras=extras)
        L, B, kf, kind = nigm_kernel(problem.s, mvc, delta, M, problem.kernel_args)
        t2 = time.perf_counter()
        if kf >= 0:  # the grid and the greedy passes failed here; the problem may still be feasible
            why = {1: "no grid level is followable", 2: "no feasible grid state", 3: "the profile stalls at rest"}[kind]
            return failed(self.name, problem, "failed", f"{why} at s = {problem.s[kf]:.6f} (grid M = {M})",
                          build_time=t1 - t0, solve_time=t2 - t1, extras=extras)
        extras.update(level_path=L, backward_levels=B)
        return Solution(self.name, problem.s.copy(), L * delta, "feasible", build_time=t1 - t0, solve_time=t2 - t1,
                        exact=True, extras=extras)
