"""Debrouwere's sequential convex programming (Debrouwere et al. 2013, IEEE T-RO 29(6);
methods.md section 5): the convex-concave procedure on the SOCP of solvers/socp.py.

Start from the feasible `socp` solution (x^0). Iteration i solves the SOCP with every gamma > 0
row's sqrt(x_k) replaced by its tangent at the last iterate,
    sqrt(x_k) <= sqrt(x*_k)/2 + x_k / (2 sqrt(x*_k)),   x*_k = max(x^{i-1}_k, floor),
a global upper bound (sqrt is concave), so every iterate holds the exact rows and the previous
iterate is feasible for the next subproblem: T never increases. Under the interpolation scheme
(socp.py) every row block gets the tangent at the last iterate's state of its own point: x*_k for
the near rows of segment k, x*_{k+1} for its far-end rows. It stops at a stationary point of
the exact problem (a local optimum) when the relative improvement falls below `rel_tol`.

Only the tangent coefficients change between iterations: they are the only entries of the one
assembled conic problem (the cache of _convex.convex_model) that are refilled, so no iteration
assembles the problem again.

Numerics. The rows are scaled by their bounds (O(1)) and x* is floored at
`tangent_floor * max sd_vel^2`, well above 0. Every iterate is recomputed from b and checked
against the exact rows (_rows.make_feasible); an iterate Clarabel did not report as "Solved"
(InsufficientProgress, AlmostSolved, MaxIterations) is kept if it holds the rows and does not
increase T, otherwise the procedure stops at the previous iterate and says so in extras["stalls"].
A solved subproblem whose iterate is not better than the previous one (solver noise, about 1e-6
relative) means the fixed point is reached: the previous iterate, feasible for that subproblem, is
kept and the run counts as converged."""

import time
from dataclasses import dataclass, field

import numpy as np

from ..problem.profile import execution_time
from ..problem.row_blocks import Rows
from ._certificate import load_proof, proven
from ._convex import APPROXIMATIONS, SOLVED, clarabel_options, convex_model, socp_solution
from ._rows import make_feasible, tangent_bound
from .base import Capabilities, Settings, Solution, Solver, register


@dataclass
class SCPSettings(Settings):
    max_iter: int = 30               # SCP iterations after the SOCP start
    rel_tol: float = 1e-6            # converged when (T_prev - T) / T_prev < rel_tol
    tangent_floor: float = 1e-6      # tangent points x* are at least tangent_floor * max_k sd_vel_k^2 (well above 0)
    start_approximation: str = "mvc-tangent"  # the socp start's bound of sqrt(x): "mvc-tangent" or "velocity-limit"
    clarabel_tol: float = 1e-8       # Clarabel tol_gap_abs = tol_gap_rel = tol_feas of every subproblem
    clarabel_max_iter: int = 200     # Clarabel interior-point iterations per subproblem
    feas_tol: float = 1e-8           # largest row residual (relative to the row's bound) accepted in an iterate


@dataclass
class Iterate:
    sd: np.ndarray
    T: float


@dataclass
class Run:
    """The state of one SCP run: the current (best) iterate and the record kept in extras."""
    current: Iterate
    start_status: str
    converged: bool = False
    history: list = field(default_factory=list)    # T of every accepted iterate, the start first
    statuses: list = field(default_factory=list)   # Clarabel's raw status of every solve
    stalls: list = field(default_factory=list)

    def __post_init__(self):
        self.history.append(self.current.T)
        self.statuses.append(self.start_status)


@register
class SCP(Solver):
    name = "scp"
    summary = "Debrouwere 2013: SCP (tangent of sqrt at the last iterate) from the socp solution; local optimum"
    capabilities = Capabilities(viscous_friction=True, speed_dependent_torque=True)
    Settings = SCPSettings
    setting_choices = {"start_approximation": APPROXIMATIONS}

    def warm_up(self, problem) -> None:
        load_proof(problem, self.solve(problem))   # its "optimal" is held to the proof (proven)

    def _solve(self, problem) -> Solution:
        st = self.settings
        start = socp_solution("socp", problem, st.start_approximation, st.tangent_floor, clarabel_options(st),
                              st.feas_tol)
        if not start.ok:
            start.solver = self.name
            start.reason = f"socp start: {start.reason}"
            return start
        t_start = time.perf_counter()
        rows = problem.constraints.blocks
        run = Run(Iterate(start.sd, execution_time(problem.s, start.sd)), start.extras["clarabel_status"])
        convex = not rows.approximated.any()       # the SOCP start solved the exact problem
        if convex:
            run.converged = start.status == "optimal"
        else:
            self.iterate(rows, run)
        extras = {"history": run.history, "iterations": len(run.history) - 1, "subproblems": len(run.statuses) - 1,
                  "converged": run.converged, "clarabel_statuses": run.statuses, "stalls": run.stalls,
                  "start_T": run.history[0], "start_approximation": start.extras["approximation"],
                  "optimality": self.optimality(convex, run.converged)}
        sol = Solution(self.name, problem.s.copy(), run.current.sd, "optimal" if run.converged else "feasible",
                       build_time=start.build_time, solve_time=start.solve_time + time.perf_counter() - t_start,
                       exact=True, extras=extras)
        return sol if convex else proven(problem, sol)   # a converged SCP is a KKT point: held to the proof

    def iterate(self, rows: Rows, run: "Run"):
        """The convex-concave iterations (module docstring), updating `run` in place."""
        st = self.settings
        model, _ = convex_model(rows)
        floor = st.tangent_floor * float(np.max(rows.sd_max)) ** 2
        opts = clarabel_options(st)
        for i in range(1, int(st.max_iter) + 1):
            res = model.solve(*tangent_bound(run.current.sd**2, floor, rows.pt), opts)
            run.statuses.append(res.status)
            nxt, why = self.accept(rows, res)
            if nxt is None:
                run.stalls.append(f"iteration {i}: {why}; kept iteration {i - 1}")
                return
            if nxt.T > run.current.T and res.status != SOLVED:
                run.stalls.append(f"iteration {i}: Clarabel {res.status}, T rose to {nxt.T:.9f}; kept iteration {i - 1}")
                return
            run.converged = nxt.T > run.current.T * (1.0 - st.rel_tol)
            if nxt.T <= run.current.T:
                run.current = nxt
                run.history.append(nxt.T)
            if run.converged:
                return

    def optimality(self, convex: bool, converged: bool) -> str:
        if convex:
            return ("global optimum (every row convex: the SOCP start is exact)" if converged
                    else "not converged: the SOCP start (exact, every row convex) stalled")
        if converged:
            return "local optimum (stationary point of the convex-concave procedure)"
        return f"not converged (max_iter = {self.settings.max_iter} reached or an iterate stalled)"

    def accept(self, rows: Rows, res):
        """(the next iterate, "") or (None, why it cannot be used): Clarabel's point, whatever its
        status, if after cleaning it holds the exact rows."""
        if res.b is None:
            return None, f"Clarabel returned no point ({res.status})"
        rep = make_feasible(rows, np.sqrt(np.maximum(res.b, 0.0)), self.settings.feas_tol)
        if rep.sd is None:
            return None, (f"Clarabel {res.status}: the iterate violates row {rep.row} at s = {rows.s[rep.k]:.6f} "
                          f"by {rep.violation:.2e}")
        return Iterate(rep.sd, execution_time(rows.s, rep.sd)), ""
