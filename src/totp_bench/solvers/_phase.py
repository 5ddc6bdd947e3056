"""Compiled phase-plane kernels shared by the integration-type solvers (NI-like, NIGM,
reachability, the grid learners). All work in x = sd^2 on the model x_{k+1} = x_k + 2 Delta_k u_k
with u_k in the segment interval [u_lo, u_hi] of bounds.segment_bounds: the u-interval of
(k, sd_k) under collocation, intersected with that of the far end (k+1, sd_{k+1}) under
interpolation."""

import math

import numpy as np
from numba import njit

from ..problem.bounds import SEARCH_RTOL, illinois_point, illinois_update, segment_bounds, stop_ok

BISECT = 60      # steps of a bracketing search (bisection, or Illinois regula falsi) at most
_FORWARD_FAIL = {1: "the maximum deceleration cannot follow the braking curve (greedy condition fails)",
                 2: "the forward pass reaches an infeasible state", 3: "the profile would stand still"}


def ni_passes(s, mvc, args):
    """NI-like's passes (ni_like.py): the backward envelope from the end and the MVC, then the
    forward pass under it. Returns (x, B, why): x = sd^2 of the profile, B the envelope, why ""
    on success, else where and why a pass failed (a failure of the method, not a proof: the
    bisection assumes interval-shaped sets)."""
    B, kb = backward_envelope(s, mvc, args)
    if kb >= 0:
        return None, B, f"no state found that can brake towards the end at s = {s[kb]:.6f}"
    x, kf, kind = forward_under(s, B, args)
    if kf >= 0:
        return x, B, f"{_FORWARD_FAIL[kind]} at s = {s[kf]:.6f}"
    return x, B, ""


@njit(cache=True)
def max_x_reaching(k, dk, target, xmax, args):
    """Largest x in [0, xmax] at point k from which the maximum deceleration lands at or below
    `target` at k+1: x + 2 dk u_lo(k, sqrt x) <= target, with a non-empty u-interval.
    Bisection assumes that set is an interval [0, x*] (x + 2 dk u_lo nondecreasing, the greedy
    condition). Returns -1 if even x = 0 fails. Under interpolation a target of rest (0) is
    tested exactly (bounds.stop_ok)."""
    if target <= 0.0 and args.interpolation:
        return _max_x_stopping(k, dk, xmax, args)
    lo, hi = segment_bounds(k, math.sqrt(xmax), dk, args, 1)
    if lo <= hi and xmax + 2.0 * dk * lo <= target:
        return xmax
    lo, hi = segment_bounds(k, 0.0, dk, args, 1)
    if lo > hi or 2.0 * dk * lo > target:
        return -1.0
    if not args.interpolation:
        # collocation: bisection between a = 0 (lands low enough) and b = xmax (does not); where the
        # set is not an interval (the greedy condition fails) it finds the crossing it always found
        a = 0.0
        b = xmax
        for _ in range(BISECT):
            mid = 0.5 * (a + b)
            lo, hi = segment_bounds(k, math.sqrt(mid), dk, args, 1)
            if lo <= hi and mid + 2.0 * dk * lo <= target:
                a = mid
            else:
                b = mid
        return a
    # interpolation (each margin evaluation costs a far-end search): Illinois regula falsi on the
    # margin target - (x + 2 dk u_lo), bisection where the state is infeasible
    a, fa = 0.0, _landing_margin(k, dk, target, 0.0, args)
    b, fb = xmax, _landing_margin(k, dk, target, xmax, args)
    kept = 0
    for _ in range(BISECT):
        if b - a <= SEARCH_RTOL * (1.0 + b):
            break
        c = illinois_point(a, fa, b, fb)
        a, fa, b, fb, kept = illinois_update(a, fa, b, fb, c, _landing_margin(k, dk, target, c, args), kept)
    return a


@njit(cache=True)
def _landing_margin(k, dk, target, x, args):
    """target - (x + 2 dk u_lo(k, sqrt x)); -inf where (k, sqrt x) has no u."""
    lo, hi = segment_bounds(k, math.sqrt(x), dk, args, 1)
    if lo > hi:
        return -math.inf
    return target - (x + 2.0 * dk * lo)


@njit(cache=True)
def _max_x_stopping(k, dk, xmax, args):
    """Largest x in [0, xmax] from which segment k ends exactly at rest (bisection); -1 if none."""
    if stop_ok(k, xmax, dk, args):
        return xmax
    if not stop_ok(k, 0.0, dk, args):
        return -1.0
    a = 0.0
    b = xmax
    for _ in range(BISECT):
        mid = 0.5 * (a + b)
        if stop_ok(k, mid, dk, args):
            a = mid
        else:
            b = mid
    return a


@njit(cache=True)
def backward_envelope(s, mvc, args):
    """Maximum-deceleration curve integrated backward from (1, 0) and from every MVC point (the
    discrete form of NI's switch points): B_k = max_x_reaching(k, B_{k+1}) capped by MVC_k^2.
    Returns (B, k_fail); k_fail = -1 on success, else the point where no state can brake."""
    N = s.size
    B = np.zeros(N)
    B[N - 1] = 0.0
    for k in range(N - 2, -1, -1):
        xm = mvc[k] * mvc[k] if mvc[k] > 0 else 0.0
        if mvc[k] < 0:
            return B, k
        x = max_x_reaching(k, s[k + 1] - s[k], B[k + 1], xm, args)
        if x < 0:
            return B, k
        B[k] = x
    return B, -1


@njit(cache=True)
def forward_under(s, B, args):
    """Maximum acceleration from (0, 0), never above the envelope B:
    x_{k+1} = min(x_k + 2 Delta_k u_hi(k, sd_k), B_{k+1}). Returns (x, k_fail, kind) with kind
    1 = the required deceleration is below u_lo (greedy condition fails), 2 = infeasible state,
    3 = the profile would stand still (x_k = x_{k+1} = 0: infinite time). A single interior
    point at rest is allowed (the arm stops there and starts again)."""
    N = s.size
    x = np.zeros(N)
    for k in range(N - 1):
        dk = s[k + 1] - s[k]
        lo, hi = segment_bounds(k, math.sqrt(x[k]), dk, args)
        if lo > hi:
            return x, k, 2
        nxt = x[k] + 2.0 * dk * hi
        if nxt > B[k + 1]:
            nxt = B[k + 1]
        u = (nxt - x[k]) / (2.0 * dk)
        if u < lo - 1e-9 * (1.0 + abs(lo)):
            return x, k, 1
        if nxt < -1e-12 * (1.0 + x[k]):  # even u_hi brakes below sd = 0: no admissible step
            return x, k, 2
        if nxt <= 0.0 and x[k] <= 0.0 and k + 1 < N - 1:
            return x, k, 3
        x[k + 1] = nxt if nxt > 0.0 else 0.0
    return x, -1, 0
