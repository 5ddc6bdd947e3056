"""The action range of the grid MDP (paper section 4.2, eqs. 19-22, on the grid of section 4.12),
shared by the grid learners (q-learning, iql, iavrl, iavrl-plus) and grid-dp.

Grid (section 4.12): sd levels i * delta, i = 0..M, delta = max_k(velocity-limit sd) / M
(`_levels.grid_delta`, the same grid as NIGM). A state is (k, i); an action is the level j of the
next point inside the action range of section 4.2: [sd_min,k+1, sd_max,k+1] of eqs. (21)-(22) from
u_lo/u_hi at (k, i * delta) (eqs. 19-20), mapped to levels with NIGM's rounding (`level_floor`,
`level_ceil`), capped at M, j >= 1 except at the last point, where the only action is j = 0 and it
exists only if level 0 lies inside the last range (success = reaching s = 1 at sd = 0). A state
whose u-interval is empty or whose velocity limit is exceeded (`accel_bounds` gives (inf, -inf)),
or that cannot move, has an empty range: it violates (step 7 of section 5.1)."""

import math

import numpy as np
from numba import njit

from ..problem.bounds import accel_bounds, far_ok
from ._levels import RANGE_TOL, level_floor


@njit(cache=True, inline="always")
def level_ceil(v, delta):
    """Smallest level j with j * delta >= v (1 - RANGE_TOL), NIGM's lower-end test."""
    t = v * (1.0 - RANGE_TOL)
    j = int(math.ceil(t / delta))
    if j > 0 and (j - 1) * delta >= t:
        j -= 1
    elif j * delta < t:
        j += 1
    return j


@njit(cache=True, inline="always")
def far_level_ok(k, i, j, s, delta, args):
    """Interpolation scheme: does the step (k, i) -> (k+1, j) hold the limits at its far end
    (k+1, j delta) with its own acceleration?"""
    a, b = i * delta, j * delta
    return far_ok(k + 1, b * b, (b * b - a * a) / (2.0 * (s[k + 1] - s[k])), args)


@njit(cache=True)
def far_levels(k, i, jlo, jhi, s, delta, args):
    """[jlo, jhi] narrowed to the levels whose step also holds at the far end (interpolation),
    assuming they form one run of levels (as the near-end range does): bisection on the levels
    from a feasible one (an end, or one of 32 evenly spaced levels)."""
    ok_hi = far_level_ok(k, i, jhi, s, delta, args)
    ok_lo = far_level_ok(k, i, jlo, s, delta, args)
    if ok_hi and ok_lo:
        return jlo, jhi
    a = -1
    if ok_lo:
        a = jlo
    elif ok_hi:
        a = jhi
    else:
        n = min(32, jhi - jlo)
        for t in range(1, n):
            j = jlo + (jhi - jlo) * t // n
            if far_level_ok(k, i, j, s, delta, args):
                a = j
                break
        if a < 0:
            return 1, 0
    top = jhi if ok_hi else _level_edge(k, i, a, jhi, s, delta, args)
    bot = jlo if ok_lo else _level_edge(k, i, a, jlo, s, delta, args)
    return bot, top


@njit(cache=True)
def _level_edge(k, i, good, bad, s, delta, args):
    """The last feasible level from `good` towards the infeasible `bad` (either direction),
    by bisection on the levels."""
    while abs(bad - good) > 1:
        mid = (good + bad) // 2
        if far_level_ok(k, i, mid, s, delta, args):
            good = mid
        else:
            bad = mid
    return good


@njit(cache=True)
def action_range(k, i, s, delta, M, args):
    """Levels [jlo, jhi] reachable from (k, i) at point k+1 (eqs. 19-22); empty (jlo > jhi) when
    the state violates (u_lo > u_hi or a velocity limit) or cannot move. Point k+1 = N-1 admits
    only j = 0, and only if sd_min,k+1 = 0. Under the interpolation scheme the range keeps only
    the levels whose step also holds the limits at (k+1, j delta) (far_levels)."""
    sd = i * delta
    lo, hi = accel_bounds(k, sd, args)
    if lo > hi:
        return 1, 0
    dk = s[k + 1] - s[k]
    smax2 = sd * sd + 2.0 * dk * hi
    if smax2 < 0.0:
        return 1, 0
    jlo = level_ceil(math.sqrt(max(0.0, sd * sd + 2.0 * dk * lo)), delta)
    if k + 2 == s.size:
        if jlo == 0 and (not args.interpolation or far_level_ok(k, i, 0, s, delta, args)):
            return 0, 0
        return 1, 0
    jlo, jhi = max(jlo, 1), min(M, level_floor(math.sqrt(smax2), delta))
    if args.interpolation and jlo <= jhi:
        return far_levels(k, i, jlo, jhi, s, delta, args)
    return jlo, jhi


@njit(cache=True)
def pair_ok(L, s, delta, M, args):
    """ok[k]: (k, L_k) -> (k+1, L_{k+1}) is an action of the grid MDP (L_{k+1} inside the range of
    a non-violating (k, L_k)); state_ok[k]: the state (k, L_k) has a non-empty range."""
    N = s.size
    ok = np.zeros(N - 1, np.bool_)
    state_ok = np.zeros(N, np.bool_)
    state_ok[N - 1] = L[N - 1] == 0
    for k in range(N - 1):
        jlo, jhi = action_range(k, L[k], s, delta, M, args)
        state_ok[k] = jlo <= jhi
        ok[k] = jlo <= L[k + 1] <= jhi
    return ok, state_ok
