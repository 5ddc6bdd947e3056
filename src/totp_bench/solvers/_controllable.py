"""The controllable-set kernels of reachability (TOPP-RA's backward controllable sets and greedy
forward pass, Pham & Pham, IEEE T-RO 34(3), 2018; methods.md section 2), with the sd-linear rows
kept exact; the reasoning is in reachability.py's docstring, the kernels here.

Collocation: per point the rows split into upper u-bounds P, lower u-bounds Q and state rows S
(split_rows, quadratics in y = sd); the ends of each set K_k = [lo_k, hi_k] come from an exact
root walk (controllable_sets); greedy_forward checks the greedy-optimality condition at every
uncapped step; upper_profile bounds every feasible profile from above (the certificate's box).
Interpolation: the same sets on the segment intervals of bounds.segment_bounds
(controllable_sets_segments, greedy_segments)."""

import math
from typing import NamedTuple

import numpy as np
from numba import njit

from ..problem.bounds import accel_bounds, far_accel_bounds, segment_bounds
from ._phase import BISECT, max_x_reaching

ALPHA_TOL = 1e-12    # |alpha| of a row (rows are O(1)) below this: the row does not bound u
KERNEL_RTOL = 1e-8   # rows and the u-interval kernel are two codings of one limit set: agreement

# outcome codes of the kernels
OK, EMPTY, NO_CONVERGENCE, START, OUTSIDE, KERNEL = range(6)


@njit(cache=True, inline="always")
def _in_kernel(u, lo, hi):
    """u inside the kernel's u-interval [lo, hi] up to KERNEL_RTOL; lo = inf marks an infeasible state."""
    slack = KERNEL_RTOL * (1.0 + abs(lo) + abs(hi))
    return lo != math.inf and lo - slack <= u <= hi + slack


# --- quadratics ------------------------------------------------------------------------
@njit(cache=True, inline="always")
def _quad(c2, c1, c0, y):
    return (c2 * y + c1) * y + c0


@njit(cache=True)
def _roots(a, b, c):
    """Real roots r1 <= r2 of a y^2 + b y + c (numerically stable form); (nan, nan) if none."""
    if a == 0.0:
        if b == 0.0:
            return math.nan, math.nan
        r = -c / b
        return r, r
    d = b * b - 4.0 * a * c
    if d < 0.0:
        return math.nan, math.nan
    q = -0.5 * (b + math.copysign(math.sqrt(d), b))
    if q == 0.0:
        return 0.0, 0.0
    r1 = q / a
    r2 = c / q
    return (r1, r2) if r1 <= r2 else (r2, r1)


@njit(cache=True)
def _root_below(a, b, c, y):
    """Largest root in [0, y) of a quadratic positive at y (-1 if none: positive on all [0, y])."""
    r1, r2 = _roots(a, b, c)
    if r2 == r2:
        if 0.0 <= r2 < y:
            return r2
        if 0.0 <= r1 < y:
            return r1
    return -1.0


@njit(cache=True)
def _root_above(a, b, c, y):
    """Smallest root above y of a quadratic positive at y (inf if none)."""
    r1, r2 = _roots(a, b, c)
    if r1 == r1:
        if r1 > y:
            return r1
        if r2 > y:
            return r2
    return math.inf


# --- the rows as quadratics in y ---------------------------------------------------------
class RowTables(NamedTuple):
    """The rows of every point split by the sign of alpha (split_rows): upper u-bounds P, lower
    u-bounds Q as (c2, c1, c0) of u = c2 y^2 + c1 y + c0, state rows S as (beta, gamma, delta);
    (N, R, 3) each, with the count per point."""
    up: np.ndarray
    nup: np.ndarray
    lo: np.ndarray
    nlo: np.ndarray
    st: np.ndarray
    nst: np.ndarray


def row_tables(point_rows) -> RowTables:
    """RowTables of the point rows (alpha, beta, gamma, delta, ...) of constraints.point_rows."""
    return RowTables(*split_rows(*point_rows[:4]))


@njit(cache=True)
def split_rows(alpha, beta, gamma, delta):
    """Per point: upper u-bounds P (alpha > 0), lower u-bounds Q (alpha < 0) as (c2, c1, c0) of
    u = c2 y^2 + c1 y + c0, and state rows S (alpha = 0) as (beta, gamma, delta), with counts.
    Each table is as wide as its largest count (at least 1); entries beyond a point's count are
    not set (every reader stops at the count)."""
    N, R = alpha.shape
    nup = np.zeros(N, np.int64)
    nlo = np.zeros(N, np.int64)
    nst = np.zeros(N, np.int64)
    for k in range(N):
        for r in range(R):
            a = alpha[k, r]
            if a > ALPHA_TOL:
                nup[k] += 1
            elif a < -ALPHA_TOL:
                nlo[k] += 1
            else:
                nst[k] += 1
    wu = max(1, nup.max()) if N else 1
    wl = max(1, nlo.max()) if N else 1
    ws = max(1, nst.max()) if N else 1
    up = np.empty((N, wu, 3))
    lo = np.empty((N, wl, 3))
    st = np.empty((N, ws, 3))
    for k in range(N):
        iu = 0
        il = 0
        js = 0
        for r in range(R):
            a = alpha[k, r]
            if a > ALPHA_TOL:
                up[k, iu, 0] = -beta[k, r] / a
                up[k, iu, 1] = -gamma[k, r] / a
                up[k, iu, 2] = -delta[k, r] / a
                iu += 1
            elif a < -ALPHA_TOL:
                lo[k, il, 0] = -beta[k, r] / a
                lo[k, il, 1] = -gamma[k, r] / a
                lo[k, il, 2] = -delta[k, r] / a
                il += 1
            else:
                st[k, js, 0] = beta[k, r]
                st[k, js, 1] = gamma[k, r]
                st[k, js, 2] = delta[k, r]
                js += 1
    return up, nup, lo, nlo, st, nst


@njit(cache=True)
def _active(tab, n, k, y, sign):
    """Index and value of the binding bound at y: argmin of the rows (sign = 1, upper bounds) or
    argmax (sign = -1, lower bounds); (-1, sign * inf) without rows."""
    best = sign * math.inf
    ib = -1
    for i in range(n[k]):
        v = _quad(tab[k, i, 0], tab[k, i, 1], tab[k, i, 2], y)
        if sign * v < sign * best:
            best = v
            ib = i
    return ib, best


@njit(cache=True)
def _probe(k, y, dk, xlo, xhi, last, up, nup, lo, nlo, st, nst, tol):
    """Test y against the conditions of K_k (module docstring); the next stage's set is [xlo, xhi]
    in x unless `last`. Returns (ok, down, up): ok when no condition is violated by more than tol
    (relative); otherwise the nearest y below (above) that every violated condition excludes up
    to: the smallest of their largest roots below y (-1 if one has none), and the largest of their
    smallest roots above y (inf if one has none)."""
    down = math.inf
    upw = -math.inf
    ok = True
    for i in range(nst[k]):
        c2, c1, c0 = st[k, i, 0], st[k, i, 1], st[k, i, 2]
        if _quad(c2, c1, c0, y) > tol:
            ok = False
            down = min(down, _root_below(c2, c1, c0, y))
            upw = max(upw, _root_above(c2, c1, c0, y))
    ip, pv = _active(up, nup, k, y, 1.0)
    iq, qv = _active(lo, nlo, k, y, -1.0)
    if ip >= 0 and iq >= 0 and qv - pv > tol * (1.0 + abs(qv) + abs(pv)):
        c2 = lo[k, iq, 0] - up[k, ip, 0]
        c1 = lo[k, iq, 1] - up[k, ip, 1]
        c0 = lo[k, iq, 2] - up[k, ip, 2]
        ok = False
        down = min(down, _root_below(c2, c1, c0, y))
        upw = max(upw, _root_above(c2, c1, c0, y))
    if not last:
        if iq >= 0 and y * y + 2.0 * dk * qv - xhi > tol * (1.0 + xhi):
            c2 = 1.0 + 2.0 * dk * lo[k, iq, 0]
            c1 = 2.0 * dk * lo[k, iq, 1]
            c0 = 2.0 * dk * lo[k, iq, 2] - xhi
            ok = False
            down = min(down, _root_below(c2, c1, c0, y))
            upw = max(upw, _root_above(c2, c1, c0, y))
        if ip >= 0 and xlo - y * y - 2.0 * dk * pv > tol * (1.0 + xlo):
            c2 = -1.0 - 2.0 * dk * up[k, ip, 0]
            c1 = -2.0 * dk * up[k, ip, 1]
            c0 = xlo - 2.0 * dk * up[k, ip, 2]
            ok = False
            down = min(down, _root_below(c2, c1, c0, y))
            upw = max(upw, _root_above(c2, c1, c0, y))
    return ok, down, upw


# --- backward pass: controllable sets ----------------------------------------------------
@njit(cache=True)
def _set_ends(k, ybar, dk, xlo, xhi, last, up, nup, lo, nlo, st, nst, tol, max_walk):
    """(lo_k, hi_k, code) of K_k in sd within [0, ybar], by the root walk down from ybar and up
    from 0."""
    top = ybar
    for it in range(max_walk + 1):
        if it == max_walk:
            return 0.0, 0.0, NO_CONVERGENCE
        ok, down, _ = _probe(k, top, dk, xlo, xhi, last, up, nup, lo, nlo, st, nst, tol)
        if ok:
            break
        if down < 0.0:
            return 0.0, 0.0, EMPTY
        top = down
    bot = 0.0
    for it in range(max_walk + 1):
        if it == max_walk:
            return 0.0, 0.0, NO_CONVERGENCE
        ok, _, upw = _probe(k, bot, dk, xlo, xhi, last, up, nup, lo, nlo, st, nst, tol)
        if ok:
            break
        if upw >= top:
            bot = top
            break
        bot = upw
    return bot, top, OK


@njit(cache=True)
def controllable_sets(s, ybar, tables, tol, max_walk):
    """K_k = [lo_k, hi_k] (in sd) backwards from K_{N-1} = {0} (rest at the end).
    Returns (lo, hi, k_fail, code); k_fail = -1 on success."""
    up, nup, lo, nlo, st, nst = tables.up, tables.nup, tables.lo, tables.nlo, tables.st, tables.nst
    N = s.size
    klo = np.zeros(N)
    khi = np.zeros(N)
    a, b, code = _set_ends(N - 1, 0.0, 0.0, 0.0, 0.0, True, up, nup, lo, nlo, st, nst, tol, max_walk)
    if code != OK:
        return klo, khi, N - 1, code
    for k in range(N - 2, -1, -1):
        a, b, code = _set_ends(k, ybar[k], s[k + 1] - s[k], klo[k + 1] ** 2, khi[k + 1] ** 2, False,
                               up, nup, lo, nlo, st, nst, tol, max_walk)
        if code != OK:
            return klo, khi, k, code
        klo[k] = a
        khi[k] = b
    return klo, khi, -1, OK


# --- forward pass: greedy, with its optimality condition checked -------------------------
@njit(cache=True)
def _covered(k, a, b, level, dk, up, nup):
    """Whether min_p (y^2 + 2 dk P_p(y)) <= level on all of [a, b]: the sublevel intervals of the
    upper rows, clipped to [a, b], cover it (sweep in order of left ends)."""
    n = nup[k]
    left = np.empty(2 * n)
    right = np.empty(2 * n)
    m = 0
    for p in range(n):
        c2 = 1.0 + 2.0 * dk * up[k, p, 0]
        c1 = 2.0 * dk * up[k, p, 1]
        c0 = 2.0 * dk * up[k, p, 2] - level
        r1, r2 = _roots(c2, c1, c0)
        if r1 != r1:                      # no real root: one sign everywhere
            if _quad(c2, c1, c0, a) <= 0.0:
                left[m], right[m] = a, b
                m += 1
        elif c2 > 0.0:                    # convex: [r1, r2]
            left[m], right[m] = max(a, r1), min(b, r2)
            m += 1
        elif c2 < 0.0:                    # concave: (-inf, r1] and [r2, inf)
            left[m], right[m] = a, min(b, r1)
            left[m + 1], right[m + 1] = max(a, r2), b
            m += 2
        elif c1 > 0.0:                    # increasing line: (-inf, r1]
            left[m], right[m] = a, min(b, r1)
            m += 1
        else:                             # decreasing line: [r1, inf)
            left[m], right[m] = max(a, r1), b
            m += 1
    order = np.argsort(left[:m])
    reach = a
    started = False
    eps = 1e-12 * (1.0 + abs(b))
    for j in order:
        if right[j] < left[j]:
            continue
        if left[j] > reach + eps:
            return False
        reach = max(reach, right[j])
        started = True
    return started and reach >= b - eps


@njit(cache=True)
def _greedy_ok(k, y, ylo, ip, dk, up, nup, tol):
    """R(y') = y'^2 + 2 dk u_hi(y') <= R(y) for all y' in [ylo, y] (module docstring). Fast path:
    the active row alone bounds R from above; else the exact covering test over all upper rows."""
    c2 = 1.0 + 2.0 * dk * up[k, ip, 0]
    c1 = 2.0 * dk * up[k, ip, 1]
    c0 = 2.0 * dk * up[k, ip, 2]
    level = _quad(c2, c1, c0, y)
    level += tol * (1.0 + abs(level))
    worst = max(_quad(c2, c1, c0, ylo), _quad(c2, c1, c0, y))
    if c2 < 0.0:
        v = -c1 / (2.0 * c2)
        if ylo < v < y:
            worst = max(worst, _quad(c2, c1, c0, v))
    if worst <= level:
        return True
    return _covered(k, ylo, y, level, dk, up, nup)


@njit(cache=True)
def greedy_forward(s, klo, khi, tables, tol, kargs):
    """Greedy pass from rest: x_{k+1} = min(hi_{k+1}^2, x_k + 2 Delta_k u_hi). Returns (sd, k_fail,
    code, capped, unproven): code START (0 not in K_0), OUTSIDE (the step leaves K_{k+1}: the set
    is not an interval there) or KERNEL (rows and kernel disagree) stop the pass; unproven[k] marks
    the uncapped steps whose optimality condition fails (the pass goes on: the profile stays
    feasible, only its optimality is no longer proven)."""
    up, nup, lo, nlo, st, nst = tables.up, tables.nup, tables.lo, tables.nlo, tables.st, tables.nst
    N = s.size
    y = np.zeros(N)
    capped = np.zeros(N - 1, np.bool_)
    unproven = np.zeros(N - 1, np.bool_)
    if klo[0] > 0.0:
        return y, 0, START, capped, unproven
    for k in range(N - 1):
        dk = s[k + 1] - s[k]
        yk = y[k]
        ip, pv = _active(up, nup, k, yk, 1.0)
        xcap = khi[k + 1] ** 2
        xnext = yk * yk + 2.0 * dk * pv
        if xnext >= xcap:
            xnext = xcap
            capped[k] = True
        elif not _greedy_ok(k, yk, klo[k], ip, dk, up, nup, tol):
            unproven[k] = True
        y1 = math.sqrt(max(xnext, 0.0))
        j = min(k + 2, N - 1)
        ok, _, _ = _probe(k + 1, y1, s[j] - s[k + 1], klo[j] ** 2, khi[j] ** 2, k + 1 == N - 1,
                          up, nup, lo, nlo, st, nst, tol)
        if not ok:
            return y, k, OUTSIDE, capped, unproven
        u = (y1 * y1 - yk * yk) / (2.0 * dk)
        ulo, uhi = accel_bounds(k, yk, kargs)
        if not _in_kernel(u, ulo, uhi):
            return y, k, KERNEL, capped, unproven
        y[k + 1] = y1
    return y, -1, OK, capped, unproven


@njit(cache=True)
def upper_profile(s, klo, khi, tables):
    """A pointwise upper bound on every feasible profile, so T(bound) <= T_opt:
    U_{k+1} = min(hi_{k+1}, sqrt(min_p max_{[lo_k, U_k]} (y^2 + 2 Delta_k P_p(y)))), U_0 = 0."""
    up, nup = tables.up, tables.nup
    N = s.size
    U = np.zeros(N)
    for k in range(N - 1):
        dk = s[k + 1] - s[k]
        a = klo[k]
        b = U[k]
        best = math.inf
        for p in range(nup[k]):
            c2 = 1.0 + 2.0 * dk * up[k, p, 0]
            c1 = 2.0 * dk * up[k, p, 1]
            c0 = 2.0 * dk * up[k, p, 2]
            top = max(_quad(c2, c1, c0, a), _quad(c2, c1, c0, b))
            if c2 < 0.0 and a < -c1 / (2.0 * c2) < b:
                top = max(top, _quad(c2, c1, c0, -c1 / (2.0 * c2)))
            best = min(best, top)
        U[k + 1] = math.sqrt(max(0.0, min(khi[k + 1] ** 2, best)))
    return U


# --- the interpolation scheme: sets on the segment intervals ----------------------------------
@njit(cache=True)
def _min_x_reaching(k, dk, target, xmax, args):
    """Smallest x in [0, xmax] whose maximum acceleration reaches `target` at k+1:
    x + 2 dk u_hi >= target with a non-empty segment interval (bisection); -1 if none."""
    lo, hi = segment_bounds(k, 0.0, dk, args, 2)
    if lo <= hi and 2.0 * dk * hi >= target:
        return 0.0
    lo, hi = segment_bounds(k, math.sqrt(xmax), dk, args, 2)
    if not (lo <= hi and xmax + 2.0 * dk * hi >= target):
        return -1.0
    a = 0.0
    b = xmax
    for _ in range(BISECT):
        mid = 0.5 * (a + b)
        lo, hi = segment_bounds(k, math.sqrt(mid), dk, args, 2)
        if lo <= hi and mid + 2.0 * dk * hi >= target:
            b = mid
        else:
            a = mid
    return b


@njit(cache=True)
def controllable_sets_segments(s, mvc, args):
    """K_k = [lo_k, hi_k] (in sd) on the segment intervals (interpolation scheme), backwards
    from K_{N-1} = {0}. Returns (lo, hi, k_fail, code) like controllable_sets."""
    N = s.size
    klo = np.zeros(N)
    khi = np.zeros(N)
    for k in range(N - 2, -1, -1):
        if mvc[k] < 0.0:
            return klo, khi, k, EMPTY
        dk = s[k + 1] - s[k]
        xm = mvc[k] * mvc[k]
        top = max_x_reaching(k, dk, khi[k + 1] ** 2, xm, args)
        if top < 0.0:
            return klo, khi, k, EMPTY
        bot = _min_x_reaching(k, dk, klo[k + 1] ** 2, top, args)
        if bot < 0.0:
            return klo, khi, k, EMPTY
        klo[k] = math.sqrt(bot)
        khi[k] = math.sqrt(top)
    return klo, khi, -1, OK


@njit(cache=True)
def greedy_segments(s, klo, khi, args):
    """Greedy pass on the segment intervals: x_{k+1} = min(hi_{k+1}^2, x_k + 2 Delta_k u_hi);
    each step checked against both ends' rows. Returns (sd, k_fail, code)."""
    N = s.size
    y = np.zeros(N)
    if klo[0] > 0.0:
        return y, 0, START
    for k in range(N - 1):
        dk = s[k + 1] - s[k]
        lo, hi = segment_bounds(k, y[k], dk, args, 2)   # u_lo: the near end; the far end is checked below
        if lo > hi:
            return y, k, KERNEL
        x1 = min(khi[k + 1] ** 2, y[k] * y[k] + 2.0 * dk * hi)
        u = (x1 - y[k] * y[k]) / (2.0 * dk)
        slack = KERNEL_RTOL * (1.0 + abs(lo) + abs(hi))
        if u < lo - slack:
            return y, k, OUTSIDE
        if x1 < klo[k + 1] ** 2 * (1.0 - KERNEL_RTOL) - 1e-300:
            return y, k, OUTSIDE
        flo, fhi = far_accel_bounds(k + 1, math.sqrt(max(x1, 0.0)), args)
        if not _in_kernel(u, flo, fhi):
            return y, k, KERNEL
        y[k + 1] = math.sqrt(max(x1, 0.0))
    return y, -1, OK
