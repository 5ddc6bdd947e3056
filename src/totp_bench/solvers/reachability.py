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

import math
import time
from dataclasses import dataclass

import numpy as np
from numba import njit

from ..errors import ProblemError
from ..problem.profile import execution_time
from ..problem.bounds import accel_bounds_arrays, segment_bounds
from ._kkt import polish
from ._phase import BISECT, max_x_reaching
from .base import Capabilities, Settings, Solution, Solver, failed, register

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
@njit(cache=True)
def split_rows(alpha, beta, gamma, delta):
    """Per point: upper u-bounds P (alpha > 0), lower u-bounds Q (alpha < 0) as (c2, c1, c0) of
    u = c2 y^2 + c1 y + c0, and state rows S (alpha = 0) as (beta, gamma, delta), with counts."""
    N, R = alpha.shape
    up = np.zeros((N, R, 3))
    lo = np.zeros((N, R, 3))
    st = np.zeros((N, R, 3))
    nup = np.zeros(N, np.int64)
    nlo = np.zeros(N, np.int64)
    nst = np.zeros(N, np.int64)
    for k in range(N):
        for r in range(R):
            a = alpha[k, r]
            if a > ALPHA_TOL:
                i = nup[k]
                up[k, i, 0] = -beta[k, r] / a
                up[k, i, 1] = -gamma[k, r] / a
                up[k, i, 2] = -delta[k, r] / a
                nup[k] += 1
            elif a < -ALPHA_TOL:
                i = nlo[k]
                lo[k, i, 0] = -beta[k, r] / a
                lo[k, i, 1] = -gamma[k, r] / a
                lo[k, i, 2] = -delta[k, r] / a
                nlo[k] += 1
            else:
                i = nst[k]
                st[k, i, 0] = beta[k, r]
                st[k, i, 1] = gamma[k, r]
                st[k, i, 2] = delta[k, r]
                nst[k] += 1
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
def controllable_sets(s, ybar, up, nup, lo, nlo, st, nst, tol, max_walk):
    """K_k = [lo_k, hi_k] (in sd) backwards from K_{N-1} = {0} (rest at the end).
    Returns (lo, hi, k_fail, code); k_fail = -1 on success."""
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
def greedy_forward(s, klo, khi, up, nup, lo, nlo, st, nst, tol, kargs):
    """Greedy pass from rest: x_{k+1} = min(hi_{k+1}^2, x_k + 2 Delta_k u_hi). Returns (sd, k_fail,
    code, capped, unproven): code START (0 not in K_0), OUTSIDE (the step leaves K_{k+1}: the set
    is not an interval there) or KERNEL (rows and kernel disagree) stop the pass; unproven[k] marks
    the uncapped steps whose optimality condition fails (the pass goes on: the profile stays
    feasible, only its optimality is no longer proven)."""
    m, c, f, g, qp, qpp, vmax, amax, lw, lT, ln, interp, cL, qL, gL = kargs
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
        ulo, uhi = accel_bounds_arrays(k, yk, m, c, f, g, qp, qpp, vmax, amax, lw, lT, ln)
        if not _in_kernel(u, ulo, uhi):
            return y, k, KERNEL, capped, unproven
        y[k + 1] = y1
    return y, -1, OK, capped, unproven


@njit(cache=True)
def upper_profile(s, klo, khi, up, nup):
    """A pointwise upper bound on every feasible profile, so T(bound) <= T_opt:
    U_{k+1} = min(hi_{k+1}, sqrt(min_p max_{[lo_k, U_k]} (y^2 + 2 Delta_k P_p(y)))), U_0 = 0."""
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
        m, c, f, g, qp, qpp, vmax, amax, lw, lT, ln, interp, cL, qL, gL = args
        flo, fhi = accel_bounds_arrays(k + 1, math.sqrt(max(x1, 0.0)), m, cL, f, gL, qp, qL, vmax, amax, lw, lT, ln)
        if not _in_kernel(u, flo, fhi):
            return y, k, KERNEL
        y[k + 1] = math.sqrt(max(x1, 0.0))
    return y, -1, OK


# --- a profile held against the u-interval kernel --------------------------------------------
@njit(cache=True)
def verify_steps(s, y, args):
    """First segment k whose u_k = (y_{k+1}^2 - y_k^2) / (2 Delta_k) leaves the kernel's u-interval
    at (s_k, y_k) (and, for the interpolation scheme, at the far end (s_{k+1}, y_{k+1}) with the
    segment's own coefficients), beyond KERNEL_RTOL; -1 if none."""
    m, c, f, g, qp, qpp, vmax, amax, lw, lT, ln, interp, cL, qL, gL = args
    for k in range(s.size - 1):
        u = (y[k + 1] ** 2 - y[k] ** 2) / (2.0 * (s[k + 1] - s[k]))
        lo, hi = accel_bounds_arrays(k, y[k], m, c, f, g, qp, qpp, vmax, amax, lw, lT, ln)
        if not _in_kernel(u, lo, hi):
            return k
        if interp:
            lo, hi = accel_bounds_arrays(k + 1, y[k + 1], m, cL, f, gL, qp, qL, vmax, amax, lw, lT, ln)
            if not _in_kernel(u, lo, hi):
                return k
    return -1


def certified_bound(problem, sd):
    """A certified lower bound on the optimal T of `problem` (either scheme), from the interior
    point started at the feasible profile sd and the Lagrangian certificate of _kkt on the box
    [lo, U] of the collocation rows (which every profile of either scheme satisfies). Returns
    dict(T_lower_bound (nan without a certificate), sd, T, converged, convex) as _kkt.polish."""
    near = problem.rows()
    tables = split_rows(*near[:4])
    klo, khi, kb, _ = controllable_sets(problem.s, problem.sd_velocity_limit, *tables, 1e-10, 200)
    if kb >= 0:
        return dict(T_lower_bound=float("nan"), converged=False, convex=False)
    hi = upper_profile(problem.s, klo, khi, tables[0], tables[1])
    lo = klo if not problem.interpolation else None
    return polish(problem, sd, hi, lo, near=near)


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
            near = problem.rows()
            tables = split_rows(*near[:4])
        except ProblemError as exc:
            return failed(self.name, problem, "failed", str(exc))
        t1 = time.perf_counter()
        tol, walk = float(self.settings.tol), int(self.settings.max_walk)
        klo, khi, kb, code = controllable_sets(problem.s, ybar, *tables, tol, walk)
        if kb >= 0:
            return self._backward_failure(problem, kb, code, t1 - t0, time.perf_counter() - t1)
        sd, kf, code, capped, unproven = greedy_forward(problem.s, klo, khi, *tables, tol, problem.kernel_args)
        times = dict(build_time=t1 - t0, solve_time=time.perf_counter() - t1)
        bad = self._forward_failure(problem, sd, kf, code, times)
        if bad is not None:
            return bad
        extras = {"controllable_sets": np.stack([klo**2, khi**2], 1), "capped": capped,
                  "unproven_s": problem.s[:-1][unproven]}
        if not unproven.any():
            return Solution(self.name, problem.s.copy(), sd, "optimal", exact=True, extras=extras, **times)
        hi = upper_profile(problem.s, klo, khi, tables[0], tables[1])
        sol = self._exact(problem, sd, lambda: polish(problem, sd, hi, klo, near=near), extras, times)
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
            return failed(self.name, problem, "infeasible", f"{why} {at}", build_time=build_time, solve_time=solve_time)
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
