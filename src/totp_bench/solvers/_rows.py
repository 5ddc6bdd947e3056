"""The exact-row check and clean-up of a solver's profile (make_feasible) on the problem's row
blocks (problem/row_blocks.Rows), the tangent bound of sqrt(x), and where an infeasible problem
fails: shared by socp, scp and casadi (no backend needed here)."""

from dataclasses import dataclass

import numpy as np

from ..problem.row_blocks import Rows
from ._phase import ni_passes
from .base import unposable

SHRINKS = (0.0, 1e-10, 1e-9, 1e-8, 1e-7, 1e-6, 1e-5, 1e-4)  # x -> (1 - eps) x, tried in order


@dataclass
class Repair:
    sd: np.ndarray | None    # the cleaned profile, None if no shrink made it feasible
    violation: float         # its largest row residual (before shrinking if sd is None)
    shrink: float            # the eps of x -> (1 - eps) x that was applied
    k: int                   # the point of the largest residual
    row: str                 # and its row label


def make_feasible(rows: Rows, sd, tol: float) -> Repair:
    """Clean a solver's profile: sd >= 0, sd_0 = sd_{N-1} = 0, then shrink x = sd^2 by the
    smallest (1 - eps) of SHRINKS that brings every row within `tol` (solver tolerances leave
    violations of about 1e-9; shrinking moves every state towards rest, which is feasible)."""
    sd = np.asarray(sd, float)
    if not np.all(np.isfinite(sd)):
        return Repair(None, np.inf, 0.0, int(np.argmin(np.isfinite(sd))), "non-finite sd")
    sd = np.maximum(sd, 0.0)
    sd[0] = sd[-1] = 0.0
    first = None
    for eps in SHRINKS:
        trial = sd * np.sqrt(1.0 - eps)
        v, k, row = rows.violation(trial)
        first = first or (v, k, row)
        if v <= tol:
            return Repair(trial, v, eps, k, row)
    return Repair(None, first[0], 0.0, first[1], first[2])


def tangent_bound(x_star, floor: float, pt=None):
    """(t0, t1) per row block of the tangent of sqrt at the state of the block's point,
    x*_pt (floored): sqrt(x) <= sqrt(x*)/2 + x / (2 sqrt(x*)) (methods.md sections 4-5); x_star
    has one entry per point, pt (Rows.pt) the point of each block (default 0..N-2, collocation).
    Zero where pt = 0 or N-1, where b = 0 makes the term exact."""
    x_star = np.asarray(x_star, float)
    N = x_star.size
    pt = np.arange(N - 1) if pt is None else np.asarray(pt)
    r = np.sqrt(np.maximum(x_star[pt], floor))
    t0, t1 = 0.5 * r, 0.5 / r
    fixed = (pt == 0) | (pt == N - 1)
    t0[fixed] = t1[fixed] = 0.0
    return t0, t1


def locate_infeasibility(problem) -> str | None:
    """Where an infeasible problem fails: the checks of the path and of rest (base.unposable), then
    the exact phase-plane passes of NI-like (_phase.ni_passes, a quick reachability-like test);
    None if they find a feasible profile."""
    bad = unposable("", problem)
    if bad is not None:
        return bad.reason
    return ni_passes(problem.s, problem.mvc, problem.kernel_args)[2] or None
