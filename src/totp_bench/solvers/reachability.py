"""Exact reachability: TOPP-RA's backward controllable sets and greedy forward pass (Pham & Pham,
IEEE T-RO 34(3), 2018) on the shared collocation problem, with the
sd-linear rows of speed-dependent torque and viscous friction kept exact (methods.md section 2),
and the exact optimum where the greedy pass is not provably optimal (_kkt.py).

Guarantee: status "optimal" only with a proof for the problem solved (either scheme): the greedy
pass's dominance where its condition holds everywhere, else the interior point's profile with a
Lagrangian certificate within opt_tol (1e-9) of T; otherwise "feasible", with the certified bound
or the reason the certificate does not hold.

Model (paper eqs. 16-17): x = sd^2, y = sd, u_k constant on segment k, x_{k+1} = x_k + 2 Delta_k u_k,
every limit imposed at (s_k, sd_k, u_k) as a canonical row alpha u + beta x + gamma y + delta <= 0
(DiscreteProblem.rows). At point k a row with alpha > 0 bounds u from above by the quadratic
P(y) = -(beta y^2 + gamma y + delta) / alpha, one with alpha < 0 from below by Q(y) (same formula),
one with alpha = 0 is a state row S(y) <= 0. So u_hi(y) = min P, u_lo(y) = max Q (eqs. 19-20) and
y lies in the controllable set K_k iff
    S(y) <= 0 for every state row,                       (feasible state)
    Q(y) - P(y) <= 0 for the active pair,                (u_lo <= u_hi)
    y^2 + 2 Delta_k Q(y) <= hi_{k+1}^2,                  (can brake into K_{k+1})
    y^2 + 2 Delta_k P(y) >= lo_{k+1}^2,                  (can speed up into K_{k+1})
all quadratic in y. The ends of K_k are found exactly by a root walk: from the top of the range
(the velocity-limit sd) step down to the largest root of a violated condition, which is violated
on the whole step, until none is violated; the bottom likewise upwards from y = 0. Both ends are
kept (K_k = [lo_k, hi_k]); no convexity and no bisection are needed.

Greedy pass: x_{k+1} = min(hi_{k+1}^2, x_k + 2 Delta_k u_hi(y_k)). It is optimal (the profile
dominates every feasible one pointwise, hence minimal T) when, wherever the step is not capped by
hi_{k+1}, R(x) = x + 2 Delta_k u_hi(sqrt x) does not exceed R(x_k) on [lo_k^2, x_k]. That is the
part of "R nondecreasing" the dominance argument uses; R itself is decreasing near x = 0 whenever
the active row has friction (gamma > 0), so the stricter test would reject every friction problem.
It is checked exactly at every uncapped step (the active row's quadratic on the range, then a
covering sweep over all upper rows). Every greedy state is verified to lie in K_{k+1}, and the
torque kernel (problem/bounds.py) is asked once more for the u-interval of every (s_k, sd_k).

Where the condition fails (it does on the reference grids, where the profile leaves the MVC and
u_hi falls steeply because a joint's inertia term m_j is nearly zero; and by 4 % on coarse grids
with tight corners), the greedy profile is feasible but not optimal. By default (exact = true) it
is the start of the interior point of _kkt.py over the whole problem, whose profile is returned
when it converges, holds every row and the kernel, and is no slower; "optimal" when the
Lagrangian certificate holds (T within opt_tol of the certified bound). With exact = false (the
greedy pass alone, TOPP-RA's answer) or where the interior point does not give a proven profile,
the greedy profile is returned with status "feasible" (greedy_failure = "failed" makes it a
failure), the s at fault in the reason, and a certified lower bound on the optimum from a
pointwise upper bound on every feasible profile (upper_profile), so the gap T / T_lower_bound - 1
is known.

Interpolation scheme (problem.py): a segment's rows hold at both of its ends, so the stage
conditions couple (y_k, y_{k+1}) through the far-end rows and are no longer quadratics in y_k
alone. There the controllable sets are computed on the segment intervals of bounds.segment_bounds
(the exact rows of both ends, the far-end set found by bisection): hi_k is the largest x_k whose
maximum deceleration lands in K_{k+1} (bisection, as _phase.max_x_reaching), lo_k the smallest
x_k whose maximum acceleration reaches lo_{k+1}; the greedy pass is the same. Both passes assume
interval-shaped sets, and the greedy-optimality condition is not checked there: the greedy
profile (every step verified against both ends' rows) starts the interior point on the stacked
rows of both ends, and its status is "optimal" only through the Lagrangian certificate (box:
the collocation rows' upper profile, which every interpolation profile satisfies too)."""

import time
from dataclasses import dataclass

import numpy as np

from ..errors import ProblemError
from ..problem.problem import violated_at_rest
from ..problem.profile import execution_time
from ._certificate import certified_bound, load_proof, verify_steps
from ._controllable import (EMPTY, KERNEL, NO_CONVERGENCE, OUTSIDE, START, controllable_sets,
                            controllable_sets_segments, greedy_forward, greedy_segments, row_tables, upper_profile)
from ._kkt import polish
from .base import Capabilities, Settings, Solution, Solver, failed, register


# --- the solver --------------------------------------------------------------------------
_REASONS = {
    START: ("infeasible", "the path cannot start from rest (0 is not in the controllable set K_0)"),
    OUTSIDE: ("failed", "the greedy step lands outside K_{k+1} (the controllable set is not an interval)"),
    KERNEL: ("failed", "the canonical rows and the u-interval kernel disagree"),
    NO_CONVERGENCE: ("failed", "the root walk for a controllable-set end did not converge"),
}
GREEDY_FAILURE = ("feasible", "failed")


@dataclass
class ReachabilitySettings(Settings):
    tol: float = 1e-10               # relative tolerance of every set condition (the canonical rows are scaled to
                                     # O(1))
    max_walk: int = 200              # root-walk steps per controllable-set end before the solve is reported failed
    greedy_failure: str = "feasible"  # status when optimality is not proven: "feasible" (verified profile, certified
                                      # gap in extras) or "failed"
    exact: bool = True               # where the greedy pass is not proven optimal: re-optimise by the interior point
                                     # (solvers/_kkt.py) and certify; false = the greedy pass alone (TOPP-RA's answer)
    opt_tol: float = 1e-9            # "optimal" when T / (certified lower bound) - 1 is at most this


@register
class Reachability(Solver):
    name = "reachability"
    summary = ("exact optimum: TOPP-RA-style controllable sets and greedy pass, then an interior point with a "
               "Lagrangian certificate where the greedy pass is not provably optimal")
    capabilities = Capabilities(viscous_friction=True, speed_dependent_torque=True)
    Settings = ReachabilitySettings
    setting_choices = {"greedy_failure": GREEDY_FAILURE}

    def warm_up(self, problem) -> None:
        load_proof(problem, self.solve(problem))

    checks_rest = False   # the controllable sets find infeasibility, at rest or not, without the MVC

    def _solve(self, problem) -> Solution:
        t0 = time.perf_counter()
        ybar = problem.sd_velocity_limit
        if problem.interpolation:
            return self._solve_segments(problem, t0)
        try:
            tables = row_tables(problem.constraints.point_rows())
        except ProblemError as exc:
            return failed(self.name, problem, "failed", str(exc))
        t1 = time.perf_counter()
        tol, walk = float(self.settings.tol), int(self.settings.max_walk)
        klo, khi, kb, code = controllable_sets(problem.s, ybar, tables, tol, walk)
        if kb >= 0:
            return self._backward_failure(problem, kb, code, t1 - t0, time.perf_counter() - t1)
        sd, kf, code, capped, unproven = greedy_forward(problem.s, klo, khi, tables, tol, problem.kernel_args)
        times = dict(build_time=t1 - t0, solve_time=time.perf_counter() - t1)
        bad = self._forward_failure(problem, sd, kf, code, times)
        if bad is not None:
            return bad
        extras = {"controllable_sets": np.stack([klo**2, khi**2], 1), "capped": capped,
                  "unproven_s": problem.s[:-1][unproven]}
        if not unproven.any():
            return Solution(self.name, problem.s.copy(), sd, "optimal", exact=True, extras=extras, **times)
        hi = upper_profile(problem.s, klo, khi, tables)
        sol = self._exact(problem, sd, lambda: polish(problem, sd, hi, klo, near=unproven), extras, times)
        return sol if sol is not None else self._unproven(problem, sd, execution_time(problem.s, hi), extras, times)

    def _solve_segments(self, problem, t0) -> Solution:
        """The interpolation scheme (module docstring): sets and greedy pass on segment intervals."""
        args = problem.kernel_args
        mvc = problem.compute_mvc()
        t1 = time.perf_counter()
        klo, khi, kb, code = controllable_sets_segments(problem.s, mvc, args)
        if kb >= 0:
            return self._backward_failure(problem, kb, code, t1 - t0, time.perf_counter() - t1)
        sd, kf, code = greedy_segments(problem.s, klo, khi, args)
        times = dict(build_time=t1 - t0, solve_time=time.perf_counter() - t1)
        bad = self._forward_failure(problem, sd, kf, code, times)
        if bad is not None:
            return bad
        extras = {"controllable_sets": np.stack([klo**2, khi**2], 1)}
        sol = self._exact(problem, sd, lambda: certified_bound(problem, sd), extras, times)
        if sol is not None:
            return sol
        return Solution(self.name, problem.s.copy(), sd, self.settings.greedy_failure, exact=True, extras=extras,
                        reason="interpolation scheme: the greedy pass is not proven optimal there", **times)

    def _exact(self, problem, sd, interior_point, extras, times) -> Solution | None:
        """With setting exact: the interior point's profile (module docstring of _kkt; its time
        counted in solve_time) when it converged, is feasible (rows to 1e-9, the kernel to
        KERNEL_RTOL) and is no slower than the greedy one; its status is "optimal" when the
        certified lower bound meets T within opt_tol. None otherwise (or without exact)."""
        if not self.settings.exact:
            return None
        t0 = time.perf_counter()
        res = interior_point()
        times["solve_time"] += time.perf_counter() - t0
        if not res.get("converged") or res["max_violation"] > 1e-9:
            return None
        T_greedy = execution_time(problem.s, sd)
        if res["T"] > T_greedy * (1.0 + 1e-12) or verify_steps(problem.s, res["sd"], problem.kernel_args) >= 0:
            return None
        y = res["sd"]
        extras.update(greedy_T=T_greedy, kkt_iterations=res["iterations"], T_lower_bound=res["T_lower_bound"])
        if res["convex"]:
            gap = res["T"] / res["T_lower_bound"] - 1.0
            extras["optimality_gap"] = gap
            if gap <= self.settings.opt_tol:
                return Solution(self.name, problem.s.copy(), y, "optimal", exact=True, extras=extras,
                                reason=f"greedy pass re-optimised by the interior point ({T_greedy / res['T'] - 1:.2e} "
                                       f"faster); certified lower bound within {max(gap, 0.0):.1e}", **times)
        if not res["convex"]:   # the loose certified bound: T of the upper profile
            extras.update(T_lower_bound=res["box_bound"], optimality_gap=res["T"] / res["box_bound"] - 1.0)
        why = ("the Lagrangian is not convex on the box of feasible profiles (upper-profile bound: at most "
               f"{extras['optimality_gap']:.2e} above the optimum)" if not res["convex"]
               else f"the certified lower bound is {extras['optimality_gap']:.2e} below T")
        return Solution(self.name, problem.s.copy(), y, self.settings.greedy_failure, exact=True, extras=extras,
                        reason=f"interior-point KKT point ({T_greedy / res['T'] - 1:.2e} faster than the greedy pass), "
                               f"not proven globally optimal: {why}", **times)

    def _forward_failure(self, problem, sd, kf, code, times) -> Solution | None:
        """The failed Solution of a greedy pass that stopped at kf, or that stands still on a
        segment (infinite time), else None."""
        if kf >= 0:
            status, why = _REASONS[code]
            return failed(self.name, problem, status, f"{why} at s = {problem.s[kf]:.6f}", **times)
        stall = np.nonzero((sd[:-1] == 0.0) & (sd[1:] == 0.0))[0]
        if stall.size:
            k = int(stall[0])
            return failed(self.name, problem, "infeasible", "the path cannot be traversed: the controllable sets "
                          f"are {{0}} on [s = {problem.s[k]:.6f}, {problem.s[k + 1]:.6f}]", **times)
        return None

    def _backward_failure(self, problem, k, code, build_time, solve_time) -> Solution:
        at = f"at s = {problem.s[k]:.6f}"
        if code == EMPTY:
            why = ("the limits are violated at rest at the end" if k == problem.N - 1 else
                   "the controllable set is empty (no state there can reach the end at rest)")
            why = f"{why} {at}"
            rest = problem.infeasible_at_rest() if k < problem.N - 1 else None
            if rest is not None:   # named first: the first point that cannot be held (the backward pass meets the last)
                why = f"{violated_at_rest(problem.s[rest])}; {why}"
            return failed(self.name, problem, "infeasible", why, build_time=build_time, solve_time=solve_time)
        status, why = _REASONS[code]
        return failed(self.name, problem, status, f"{why} {at}", build_time=build_time, solve_time=solve_time)

    def _unproven(self, problem, sd, bound, extras, times) -> Solution:
        """The greedy profile where its optimality condition fails somewhere and the interior point
        did not give a better proven profile: feasible (every step was verified), with the s at
        fault and the certified bound bound = T(upper profile) <= T_opt."""
        T = execution_time(problem.s, sd)
        where = ", ".join(f"{v:.6f}" for v in extras["unproven_s"][:5])
        more = "" if extras["unproven_s"].size <= 5 else f" and {extras['unproven_s'].size - 5} more"
        reason = (f"the greedy-optimality condition (x + 2 Delta u_hi(sqrt x) not above its value at the greedy "
                  f"state on [lo_k, x_k]) fails at s = {where}{more}; the feasible greedy profile is at most "
                  f"{T / bound - 1:.2e} (relative) slower than the optimum")
        extras.update(T_lower_bound=bound, optimality_gap=T / bound - 1.0)
        return Solution(self.name, problem.s.copy(), sd, self.settings.greedy_failure, reason=reason, exact=True,
                        extras=extras, **times)
