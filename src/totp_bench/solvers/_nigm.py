"""NIGM's kernel (paper section 4.4 on the grid of section 4.12; methods.md section 1): the
backward and forward passes of NI-like on sd levels i * delta, sd rounded DOWN to a level after
each step, the backward levels made followable: from level B_k the level B_{k+1} (or the highest
level below it) lies inside the action range (21)-(22). Shared by the solver nigm (nigm.py) and
the grid learners' prior knowledge and terminal set (section 5.1 step 3, _mdp.py), which plan
with it."""

import math

import numpy as np
from numba import njit

from ..problem.bounds import segment_bounds
from ._levels import RANGE_TOL, level_floor
from ._phase import max_x_reaching

FAILURES = {1: "no grid level is followable", 2: "no feasible grid state", 3: "the profile stalls at rest"}
# what `kind` of nigm_kernel means when it fails


@njit(cache=True)
def nigm_kernel(s, mvc, delta, levels, args):
    """Returns (levels of the profile, backward levels, k_fail, kind): k_fail = -1 and kind = 0 on
    success, else the point where the passes fail and why (FAILURES)."""
    N = s.size
    B = np.zeros(N, np.int64)
    for k in range(N - 2, -1, -1):
        if mvc[k] < 0:
            return B, B, k, 2
        dk = s[k + 1] - s[k]
        top = min(levels, level_floor(mvc[k], delta))
        xt = (B[k + 1] * delta) ** 2
        x = max_x_reaching(k, dk, xt, (top * delta) ** 2, args)
        if x < 0:
            return B, B, k, 2
        i = min(top, level_floor(math.sqrt(x), delta))
        while i >= 0:  # followable: a level <= B[k+1] inside the action range of (k, i)
            sd = i * delta
            lo, hi = segment_bounds(k, sd, dk, args)
            if lo <= hi:
                smin = math.sqrt(max(0.0, sd * sd + 2.0 * dk * lo))
                smax2 = sd * sd + 2.0 * dk * hi
                if smax2 >= 0.0:
                    j = min(B[k + 1], level_floor(math.sqrt(smax2), delta))
                    if j * delta >= smin * (1.0 - RANGE_TOL) and (j > 0 or k + 1 == N - 1):
                        break
            i -= 1
        if i < 0 or (i == 0 and k > 0):
            return B, B, k, 1
        B[k] = i
    L = np.zeros(N, np.int64)
    for k in range(N - 1):
        dk = s[k + 1] - s[k]
        sd = L[k] * delta
        lo, hi = segment_bounds(k, sd, dk, args)
        if lo > hi:
            return L, B, k, 2
        smax2 = sd * sd + 2.0 * dk * hi
        if smax2 < 0.0:
            return L, B, k, 3
        j = min(B[k + 1], level_floor(math.sqrt(smax2), delta))
        smin = math.sqrt(max(0.0, sd * sd + 2.0 * dk * lo))
        if j * delta < smin * (1.0 - RANGE_TOL):
            return L, B, k, 1
        if j == 0 and k + 1 < N - 1:
            return L, B, k, 3
        L[k + 1] = j
    return L, B, -1, 0
