"""Compiled (numba) kernels of the discrete problem: the admissible pseudo-acceleration interval
(paper eqs. 19-20) and the maximum velocity curve.

At point k with pseudo-velocity sd (x = sd^2), joint j must satisfy
    -L_j(|q'_j| sd) <= m_j u + c_j x + f_j sd + g_j <= L_j(|q'_j| sd)       (9)
    |q'_j| sd <= qd_max_j                                                      (11)
    -qdd_max_j <= q'_j u + q''_j x <= qdd_max_j          (optional, eq. 14)
with L_j the joint-side torque-speed curve of the active mode. Each joint gives an interval of u;
their intersection is [u_lo, u_hi]. The state is infeasible when u_lo > u_hi. The ends are
returned as computed (on the MVC they may cross by round-off, which callers judge with their own
tolerance); (inf, -inf) marks a state past a speed limit, or where a joint with m_j = 0 (it does
not respond to u at that point) has |c x + f sd + g| > L.

`segment_bounds` is the interval of a segment's acceleration under either constraint scheme
(problem.py): under interpolation u_k must also lie in the interval of the far end
(s_{k+1}, sqrt(x_k + 2 Delta_k u_k)), computed with the left coefficients of point k+1. That set
of u is found inside [u_lo, u_hi] of the near end by a bracketing root search on the far end's
margin (Illinois regula falsi, bisection where the far state is infeasible; the ends returned are
on the feasible side, to FAR_RTOL), assuming it is one interval, as the greedy passes of every
integration-type solver assume for the near end; where neither end of [u_lo, u_hi] holds at the
far end, FAR_SCAN interior samples look for a feasible u first."""

import math

import numpy as np
from numba import njit

M_TOL = 1e-12     # |m_j| below this: the joint is treated as not responding to u
V_TOL = 1e-9      # relative tolerance on the joint speed limit
# fast-math without the no-inf/no-nan assumptions: the kernels signal infeasibility with inf
FAST = {"nsz", "arcp", "contract", "afn"}
FAR_ITER = 80     # root-search steps for an end of the far-end set, at most
SEARCH_RTOL = 1e-13  # relative width at which a bracketing search stops (T moves by less than that)
FAR_SCAN = 32     # interior samples when neither end of the near interval holds at the far end
FAR_RTOL = 1e-12  # slack of the far-end test, relative to the size of its u-interval


@njit(cache=True, inline="always", fastmath=FAST)
def torque_limit(j, w, lim_w, lim_T, lim_n):
    """Joint j's torque limit at joint speed w >= 0: piecewise linear, last segment extended."""
    p = lim_n[j]
    i = 1
    while i < p - 1 and w > lim_w[j, i]:
        i += 1
    t0 = lim_T[j, i - 1]
    dt = lim_T[j, i] - t0
    if dt == 0.0:  # a flat segment (every constant-mode curve, the low-speed part of the others)
        return t0
    t = t0 + dt * (w - lim_w[j, i - 1]) / (lim_w[j, i] - lim_w[j, i - 1])
    return t if t > 0.0 else 0.0


@njit(cache=True, inline="always", fastmath=FAST)
def _intersect(lo, hi, coef, rest, bound):
    """[lo, hi] intersected with {u : -bound <= coef u + rest <= bound}; (inf, -inf) when coef is
    zero (|coef| <= M_TOL: the joint does not respond to u) and |rest| > bound."""
    if abs(coef) > M_TOL:
        inv = 1.0 / coef
        a = (bound - rest) * inv
        b = (-bound - rest) * inv
        if coef < 0.0:
            a, b = b, a
        return (b if b > lo else lo), (a if a < hi else hi)
    if abs(rest) > bound:
        return math.inf, -math.inf
    return lo, hi


@njit(cache=True, fastmath=FAST)
def accel_bounds_arrays(k, sd, m, c, f, g, qp, qpp, vmax, amax, lim_w, lim_T, lim_n):
    lo = -math.inf
    hi = math.inf
    x = sd * sd
    for j in range(m.shape[1]):
        w = abs(qp[k, j]) * sd
        if w > vmax[j] * (1.0 + V_TOL):
            return math.inf, -math.inf
        L = torque_limit(j, w, lim_w, lim_T, lim_n)
        lo, hi = _intersect(lo, hi, m[k, j], c[k, j] * x + f[k, j] * sd + g[k, j], L)
        if amax[j] < math.inf:
            lo, hi = _intersect(lo, hi, qp[k, j], qpp[k, j] * x, amax[j])
    return lo, hi  # the actual ends even when lo > hi: on the MVC they cross by round-off only


@njit(cache=True, inline="always")
def accel_bounds(k, sd, args):
    """(u_lo, u_hi) of the near end: point k with the coefficients ahead of it (args: KernelArgs)."""
    return accel_bounds_arrays(k, sd, args.m, args.c, args.f, args.g, args.qp, args.qpp, args.vmax, args.amax,
                               args.lim_w, args.lim_T, args.lim_n)


@njit(cache=True, inline="always")
def far_accel_bounds(k, sd, args):
    """(u_lo, u_hi) of the far end: point k with the coefficients of the piece behind it."""
    return accel_bounds_arrays(k, sd, args.m, args.c_far, args.f, args.g_far, args.qp, args.qpp_far, args.vmax,
                               args.amax, args.lim_w, args.lim_T, args.lim_n)


@njit(cache=True)
def mvc_arrays(sd_vel, args, scan=64, iters=60):
    """Maximum velocity curve: per point the largest sd in [0, sd_vel[k]] whose u-interval is not
    empty, assuming the feasible sd form one interval [0, mvc] (scan for the first infeasible
    sample, then bisect). -1 where the point is infeasible even at rest."""
    N = args.m.shape[0]
    out = np.empty(N)
    for k in range(N):
        lo, hi = accel_bounds(k, 0.0, args)
        if lo > hi:
            out[k] = -1.0
            continue
        top = sd_vel[k]
        lo, hi = accel_bounds(k, top, args)
        if lo <= hi:
            out[k] = top
            continue
        a = 0.0
        b = top
        for i in range(1, scan + 1):
            sd = top * i / scan
            lo, hi = accel_bounds(k, sd, args)
            if lo > hi:
                b = sd
                break
            a = sd
        for _ in range(iters):
            mid = 0.5 * (a + b)
            lo, hi = accel_bounds(k, mid, args)
            if lo <= hi:
                a = mid
            else:
                b = mid
        out[k] = a
    return out


@njit(cache=True)
def far_ok(k1, x1, u, args):
    """Whether acceleration u holds at point k1 with x1 = sd^2 (the far end of segment k1 - 1),
    with the left coefficients (c_left, qpp_left) of k1."""
    if x1 < 0.0:
        if x1 < -1e-14:
            return False
        x1 = 0.0
    lo, hi = far_accel_bounds(k1, math.sqrt(x1), args)
    if lo > hi + FAR_RTOL * (1.0 + abs(lo) + abs(hi)):
        return False
    tol = FAR_RTOL * (1.0 + abs(lo) + abs(hi))
    return lo - tol <= u <= hi + tol


@njit(cache=True)
def _far_margin(k, x, dk, u, args):
    """Margin of u at the far end (k+1, x + 2 dk u): min(hi' - u, u - lo') with the left
    coefficients, >= 0 where u holds there; -inf where the far state itself is infeasible. Both
    ends count for either edge: the far end's lower bound can move faster than u itself (a joint
    with a small inertia term and a large x-term), and then it bounds u from above."""
    x1 = x + 2.0 * dk * u
    if x1 < 0.0:
        if x1 < -1e-14:
            return -math.inf
        x1 = 0.0
    lo, hi = far_accel_bounds(k + 1, math.sqrt(x1), args)
    if lo == math.inf:
        return -math.inf
    tol = FAR_RTOL * (1.0 + abs(lo) + abs(hi))
    return min(hi - u, u - lo) + tol


@njit(cache=True, inline="always")
def illinois_point(a, fa, b, fb):
    """The next trial point of a bracketing search with margin fa >= 0 at a, fb < 0 (or -inf)
    at b: the regula falsi point, or the midpoint where it falls outside or fb is -inf."""
    c = 0.5 * (a + b)
    if fb != -math.inf and fb < fa:
        r = (a * fb - b * fa) / (fb - fa)
        if min(a, b) < r < max(a, b):
            c = r
    return c


@njit(cache=True, inline="always")
def illinois_update(a, fa, b, fb, c, fc, kept):
    """The bracket after trying c: the side it replaces moves; a side kept twice in a row has its
    margin halved (the Illinois rule, superlinear convergence without a stuck end)."""
    if fc >= 0.0:
        if kept == 1:
            fb *= 0.5
        return c, fc, b, fb, 1
    if kept == -1:
        fa *= 0.5
    return a, fa, c, fc, -1


@njit(cache=True)
def _far_edge(k, x, dk, a, b, args):
    """The end of the far-feasible set between a feasible u = a and an infeasible u = b (b > a for
    the upper end, b < a for the lower end): Illinois regula falsi on the margin, bisection where
    it is -inf. Returns a feasible u within round-off of the end."""
    fa = _far_margin(k, x, dk, a, args)
    fb = _far_margin(k, x, dk, b, args)
    kept = 0
    for _ in range(FAR_ITER):
        if abs(b - a) <= SEARCH_RTOL * (1.0 + abs(a) + abs(b)):
            break
        c = illinois_point(a, fa, b, fb)
        a, fa, b, fb, kept = illinois_update(a, fa, b, fb, c, _far_margin(k, x, dk, c, args), kept)
    return a


@njit(cache=True)
def segment_bounds(k, sd, dk, args, need=3):
    """(u_lo, u_hi) of segment k starting at (s_k, sd) under the problem's scheme (module
    docstring); (inf, -inf) when no u satisfies both ends. need: 1 = only u_lo is wanted, 2 = only
    u_hi (the other end is then the near end's, not cut by the far end), 3 = both."""
    lo, hi = accel_bounds(k, sd, args)
    if not args.interpolation or lo > hi:
        return lo, hi
    x = sd * sd
    if lo < -x / (2.0 * dk):   # x_{k+1} >= 0
        lo = -x / (2.0 * dk)
    if lo > hi:
        return math.inf, -math.inf
    ok_hi = far_ok(k + 1, x + 2.0 * dk * hi, hi, args)
    ok_lo = far_ok(k + 1, x + 2.0 * dk * lo, lo, args)
    if ok_hi and ok_lo:
        return lo, hi
    a = math.nan                 # a feasible u inside (lo, hi)
    if ok_lo:
        a = lo
    elif ok_hi:
        a = hi
    else:
        for i in range(1, FAR_SCAN):
            v = lo + (hi - lo) * i / FAR_SCAN
            if far_ok(k + 1, x + 2.0 * dk * v, v, args):
                a = v
                break
        if a != a:
            return math.inf, -math.inf
    top = hi if (ok_hi or not (need & 2)) else _far_edge(k, x, dk, a, hi, args)
    bot = lo if (ok_lo or not (need & 1)) else _far_edge(k, x, dk, a, lo, args)
    return bot, top


@njit(cache=True)
def stop_ok(k, x, dk, args):
    """Whether segment k can end exactly at rest from x = sd_k^2: u* = -x / (2 Delta_k) lies in the
    u-interval of (k, sd_k) and, under interpolation, in that of (k+1, 0) (left coefficients).
    Tested exactly at sd_{k+1} = 0: near rest sqrt(x_{k+1}) makes the far-end bound move with an
    infinite slope, so a small slack in x_{k+1} is a large one in u."""
    lo, hi = accel_bounds(k, math.sqrt(x), args)
    u = -x / (2.0 * dk)
    tol = FAR_RTOL * (1.0 + abs(lo) + abs(hi))
    if not (lo - tol <= u <= hi + tol):
        return False
    return (not args.interpolation) or far_ok(k + 1, 0.0, u, args)
