"""grid-dp: the exact optimum of the learners' N x M grid MDP by backward dynamic programming
(methods.md section 7), the limit every RL method on that grid can at best reach.

V(k, i) = best value of the rest of the trajectory from state (k, i) over the actions of section
4.2 (eqs. 19-22, `_grid.action_range`), from V(N-1, 0) = 0 backwards: max of the return (24)
G = sum_k sd_k, or min of the execution time T = sum_k 2 Delta_k / (sd_k + sd_{k+1}). One pass,
N * M states, each scanning its range. With terminal = "prior" or "braking" it solves the MDP the
learners face (reaching or crossing that terminal set ends a trajectory, which then follows it):
the best any learner with that setting can reach. The default, "none", is the plain grid optimum."""

import time
from dataclasses import dataclass

from ._grid import LEARNER_CAPABILITIES, build_mdp, grid_dp_kernel
from .base import Settings, Solution, Solver, failed, register, unposable
from .settings import invalid_settings

OBJECTIVES = ("return", "time")
TERMINALS = ("none", "prior", "braking")


@dataclass
class GridDPSettings(Settings):
    levels: int = 2000               # M: sd levels i * delta, delta = max_k(velocity-limit sd) / M (section 4.12;
                                     # paper grids 500..2000)
    objective: str = "return"        # "return": max G = sum sd_k (eq. 24), what the learners maximise; "time": min T
                                     # (eq. 13)
    terminal: str = "none"           # "none": the plain grid optimum; "prior" / "braking": the learners' terminal set
                                     # (section 5.1 step 3)


@register
class GridDP(Solver):
    name = "grid-dp"
    summary = "methods.md 7: exact optimum of the N x M grid MDP (backward dynamic programming)"
    capabilities = LEARNER_CAPABILITIES
    Settings = GridDPSettings
    setting_choices = {"objective": OBJECTIVES, "terminal": TERMINALS}

    def solve(self, problem) -> Solution:
        st = self.settings
        bad = invalid_settings(self, problem)
        if bad is not None:
            return bad
        t0 = time.perf_counter()
        bad = unposable(self.name, problem)   # computes the MVC, counted in the build time
        if bad is not None:
            return bad
        try:
            mdp = build_mdp(problem, int(st.levels), st.terminal)
        except ValueError as exc:
            return failed(self.name, problem, "failed", str(exc), build_time=time.perf_counter() - t0)
        t1 = time.perf_counter()
        L, value = grid_dp_kernel(mdp.s, mdp.delta, mdp.M, mdp.args, mdp.T, mdp.kT, st.objective == "time")
        t2 = time.perf_counter()
        extras = dict(mdp.info)
        if L.size == 0:
            return failed(self.name, problem, "infeasible", f"no grid trajectory from (0, 0) reaches s = 1 at sd = 0 "
                          f"(grid M = {mdp.M})", build_time=t1 - t0, solve_time=t2 - t1, extras=extras)
        extras.update(level_path=L, value=float(value))
        return Solution(self.name, problem.s.copy(), L * mdp.delta, "optimal", build_time=t1 - t0,
                        solve_time=t2 - t1, exact=True, extras=extras)
