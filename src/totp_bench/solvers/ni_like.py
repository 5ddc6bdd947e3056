"""NI-like (paper section 4.4; methods.md section 1); its grid mode NIGM is nigm.py.

Guarantees: a rest-to-rest profile that holds every limit at the grid points (both ends of every
segment under interpolation), not the optimum where the greedy condition fails (it does not test
it: status "feasible").

NI-like, our reading of the paper's reference [29] (not public): numerical integration with the
uniform-acceleration model (17)-(18) on the discretised path. (1) the maximum velocity curve per
point; (2) a backward pass with maximum deceleration from (1, 0) and from every MVC point (the
discrete switch points: wherever the forward curve would meet the MVC it must already be braking
along the curve integrated backward from there), kept below the MVC; (3) a forward pass with
maximum acceleration from (0, 0) that never rises above that backward envelope. The profile is the
lower envelope of the two. Unlike the explicit step of (21)-(22), the backward step solves the
collocation condition x_k + 2 Delta_k u_lo(k, sd_k) <= x_{k+1} for x_k (bisection), so the
constraints hold exactly at (s_k, sd_k, u_k), the same model every other solver uses."""

import time
from dataclasses import dataclass

import numpy as np

from ._phase import ni_passes
from .base import Capabilities, Settings, Solution, Solver, failed, register


@dataclass
class NILikeSettings(Settings):
    pass


@register
class NILike(Solver):
    name = "ni-like"
    summary = "paper 4.4 / ref [29]: forward max-acceleration, backward max-deceleration from the end and the MVC"
    capabilities = Capabilities(viscous_friction=True, speed_dependent_torque=True)
    Settings = NILikeSettings

    def _solve(self, problem) -> Solution:
        t0 = time.perf_counter()
        mvc = problem.mvc   # computed by the template's check of rest (Solver.solve), in build_time
        t1 = time.perf_counter()
        x, B, why = ni_passes(problem.s, mvc, problem.kernel_args)
        t2 = time.perf_counter()
        if why:  # only a point infeasible at rest (the template's check) proves the problem infeasible
            return failed(self.name, problem, "failed", why, build_time=t1 - t0, solve_time=t2 - t1)
        # "feasible", not "optimal": the greedy passes are optimal only where x + 2 Delta u_hi(x) is
        # nondecreasing, which NI-like does not check (reachability does)
        return Solution(self.name, problem.s.copy(), np.sqrt(x), "feasible", build_time=t1 - t0, solve_time=t2 - t1,
                        exact=True, extras={"mvc": mvc, "backward": np.sqrt(B)})
