"""The certificate of optimality every solver's "optimal" is held to (a status is a claim):
certified_bound (the interior point of _kkt from a feasible profile, and its Lagrangian lower
bound on the box of the controllable sets), proven (a local method's "optimal" kept only within
PROOF_RTOL of that bound), verify_steps (a profile held against the u-interval kernel), and
load_proof (the warm-up of every solver whose timed solve may reach the proof). Shared by
reachability, toppra, scp and casadi."""

import math
import time

import numpy as np
from numba import njit

from ..problem.bounds import accel_bounds, far_accel_bounds
from ..problem.profile import execution_time
from ._controllable import _in_kernel, controllable_sets, row_tables, upper_profile
from ._kkt import polish
from .base import Solution


# --- a profile held against the u-interval kernel --------------------------------------------
@njit(cache=True)
def verify_steps(s, y, args):
    """First segment k whose u_k = (y_{k+1}^2 - y_k^2) / (2 Delta_k) leaves the kernel's u-interval
    at (s_k, y_k) (and, for the interpolation scheme, at the far end (s_{k+1}, y_{k+1}) with the
    segment's own coefficients), beyond KERNEL_RTOL; -1 if none."""
    for k in range(s.size - 1):
        u = (y[k + 1] ** 2 - y[k] ** 2) / (2.0 * (s[k + 1] - s[k]))
        lo, hi = accel_bounds(k, y[k], args)
        if not _in_kernel(u, lo, hi):
            return k
        if args.interpolation:
            lo, hi = far_accel_bounds(k + 1, y[k + 1], args)
            if not _in_kernel(u, lo, hi):
                return k
    return -1


def certified_bound(problem, sd):
    """A certified lower bound on the optimal T of `problem` (either scheme), from the interior
    point started at the feasible profile sd and the Lagrangian certificate of _kkt on the box
    [lo, U] of the collocation rows (which every profile of either scheme satisfies). Returns
    dict(T_lower_bound (nan without a certificate), sd, T, converged, convex) as _kkt.polish."""
    tables = row_tables(problem.constraints.point_rows())
    klo, khi, kb, _ = controllable_sets(problem.s, problem.sd_velocity_limit, tables, 1e-10, 200)
    if kb >= 0:
        return dict(T_lower_bound=float("nan"), converged=False, convex=False)
    hi = upper_profile(problem.s, klo, khi, tables)
    lo = klo if not problem.interpolation else None
    return polish(problem, sd, hi, lo)


def load_proof(problem, sol: Solution) -> None:
    """Run the proof's code (certified_bound: the controllable sets, the interior point and its
    certificate; verify_steps) once on a small problem with a feasible profile sol: the warm-up of
    every solver whose timed solve may reach it (Solver.warm_up), since a small solve seldom does."""
    if sol.ok:
        certified_bound(problem, sol.sd)
        verify_steps(problem.s, np.ascontiguousarray(sol.sd, dtype=float), problem.kernel_args)


PROOF_RTOL = 1e-7   # a local method's "optimal" stands when its T is within this of the certified bound


def proven(problem, sol: Solution) -> Solution:
    """A local method's "optimal" held to the proof (a status is a claim): kept only when its T is
    within PROOF_RTOL of the certified lower bound of certified_bound; else "feasible", with the gap
    or why no bound exists. Other statuses pass through. Adds T_lower_bound, optimality_gap."""
    if sol.status != "optimal":
        return sol
    t0 = time.perf_counter()
    try:
        return _held_to_the_proof(problem, sol)
    finally:   # the proof is part of the solve: its time counts in solve_time
        sol.extras["proof_time"] = time.perf_counter() - t0
        sol.solve_time += sol.extras["proof_time"]


def _held_to_the_proof(problem, sol: Solution) -> Solution:
    res = certified_bound(problem, sol.sd)
    T = execution_time(problem.s, sol.sd)
    bound = res.get("T_lower_bound", float("nan"))
    sol.extras["T_lower_bound"] = bound
    if math.isfinite(bound):
        gap = T / bound - 1.0
        sol.extras["optimality_gap"] = gap
        if gap <= PROOF_RTOL:
            return sol
        why = f"T is {gap:.2e} (relative) above the certified lower bound {bound:.9f} s"
    else:
        box = res.get("box_bound", float("nan"))
        why = ("no certificate (the Lagrangian is not convex on the box of feasible profiles)"
               + (f"; the upper-profile bound leaves a gap of {T / box - 1:.2e}" if math.isfinite(box) else ""))
    sol.status = "feasible"
    sol.reason = f"{sol.solver}'s own test reports optimal, but it is not proven: {why}"
    return sol
