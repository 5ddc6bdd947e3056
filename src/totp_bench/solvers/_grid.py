"""The N x M grid MDP shared by the grid learners (q-learning, iql, iavrl) and grid-dp.

Grid (paper section 4.12): sd levels i * delta, i = 0..M, delta = max_k(velocity-limit sd) / M
(`grid_delta`, the same grid as NIGM). A state is (k, i); an action is the level j of the next
point inside the action range of section 4.2: [sd_min,k+1, sd_max,k+1] of eqs. (21)-(22) from
u_lo/u_hi at (k, i * delta) (eqs. 19-20), mapped to levels with NIGM's rounding (`level_floor`,
`level_ceil`), capped at M, j >= 1 except at the last point, where the only action is j = 0 and it
exists only if level 0 lies inside the last range (success = reaching s = 1 at sd = 0).

A state violates (step 7) when its u-interval is empty or a velocity limit is exceeded
(`accel_bounds` gives (inf, -inf)), or when it has no action; the learners add "every action has a
negative Q value". Reward and penalty (23): R = sd_k + sd_{k+1} or -mu (sd_k + sd_{k+1}); return
(24): G = sum_k sd_k.

Terminal set (section 5.1 step 3): a FOLLOWABLE suffix T_kT..T_{N-1} (T_{N-1} = 0) of a grid
trajectory: each T_{k+1} lies in the action range of (k, T_k). With prior knowledge it is the last
feasible part of the NIGM trajectory under constant torque limits checked under the active limits;
without, the final braking curve of NIGM under the active limits. A step (k, i) -> (k+1, j)
reaches it when j = T_{k+1}; it crosses it when (k, i) and (k+1, j) lie on opposite sides of
T_k, T_{k+1} (k >= kT). Either ends the episode successfully, provided T_{k+1} is itself inside
the range of (k, i): the episode's trajectory is then (k, i), (k+1, T_{k+1}), ..., (N-1, 0),
feasible on the grid by construction (methods.md section 8, first pitfall).

Q store (methods.md section 8, pitfalls 3-4): states are allocated on first visit; each owns a
contiguous block of float32 values, one per action of its range, in a pool that grows by half
(never a dense N x M x M table). Per-state summaries kept up to date by `set_q`: the best tried
action and its value, and the number of untried actions (a value of 0 = untried, Algorithm 1)."""

import dataclasses
import math
import time
from dataclasses import dataclass

import numpy as np
from numba import njit

from ..problem.bounds import accel_bounds_arrays, far_ok
from ._levels import RANGE_TOL, grid_delta, level_floor
from .base import Capabilities, Settings, Solution, Solver, failed, unposable
from .nigm import nigm_kernel   # the prior knowledge of section 5.1 step 3 is NIGM's profile
from .settings import invalid_settings

BYTES_PER_ENTRY = 4    # one float32 per action of a visited state (the tried flag is its bit pattern)
BYTES_PER_STATE = 24   # the dense per-state record of `store_new` (STATE)
INITIAL_POOL = 1 << 20  # action values allocated at start; the pool grows by half when full

SUCCESS, VIOLATION = 1, 2
RULE_Q_LEARNING, RULE_IQL, RULE_IAVRL = 0, 1, 2
EXPLORE_ALL, EXPLORE_NONNEGATIVE, EXPLORE_UNTRIED = 0, 1, 2
TIES_RANDOM, TIES_LOWEST, TIES_HIGHEST = 0, 1, 2
CONV_UNCHANGED, CONV_NO_BETTER, CONV_FIXED_POINT = 0, 1, 2

LEARNER_CAPABILITIES = Capabilities(viscous_friction=True, speed_dependent_torque=True, grid=True)


# --- the action range (section 4.2) -------------------------------------------------------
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
    m, c, f, g, qp, qpp, vmax, amax, lw, lT, ln, interp, cL, qL, gL = args
    sd = i * delta
    lo, hi = accel_bounds_arrays(k, sd, m, c, f, g, qp, qpp, vmax, amax, lw, lT, ln)
    if lo > hi:
        return 1, 0
    dk = s[k + 1] - s[k]
    smax2 = sd * sd + 2.0 * dk * hi
    if smax2 < 0.0:
        return 1, 0
    jlo = level_ceil(math.sqrt(max(0.0, sd * sd + 2.0 * dk * lo)), delta)
    if k + 2 == s.size:
        if jlo == 0 and (not interp or far_level_ok(k, i, 0, s, delta, args)):
            return 0, 0
        return 1, 0
    jlo, jhi = max(jlo, 1), min(M, level_floor(math.sqrt(smax2), delta))
    if interp and jlo <= jhi:
        return far_levels(k, i, jlo, jhi, s, delta, args)
    return jlo, jhi


@njit(cache=True, inline="always")
def hits_terminal(k, i, j, jlo, jhi, T, kT):
    """Step 6: does (k, i) -> (k+1, j) reach or cross the terminal set with T_{k+1} in range?"""
    if k + 1 < kT:
        return False
    t1 = T[k + 1]
    if t1 < jlo or t1 > jhi:
        return False
    if j == t1:
        return True
    if k < kT:
        return False
    t0 = T[k]
    return (i < t0 and j > t1) or (i > t0 and j < t1)


# --- terminal set and prior knowledge (section 5.1 step 3) ----------------------------------
@njit(cache=True)
def _pair_ok(L, s, delta, M, args):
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


def followable_suffix(L, ok):
    """First index kT of the longest suffix of L along which every step is an action (ok)."""
    kT = len(L) - 1
    while kT > 0 and ok[kT - 1]:
        kT -= 1
    return kT


@dataclass
class GridMDP:
    """Everything a grid solver needs besides the Q values."""
    s: np.ndarray
    delta: float
    M: int
    args: tuple
    T: np.ndarray             # terminal levels, -1 before kT
    kT: int                   # first point of the terminal set
    prior_k: np.ndarray       # prior knowledge: (k, level at k, level at k+1, sign +1/-1)
    prior_i: np.ndarray
    prior_j: np.ndarray
    prior_sign: np.ndarray
    info: dict


def _terminal(L, kT):
    T = np.full(L.size, -1, np.int64)
    T[kT:] = L[kT:]
    return T


def _nigm_levels(problem, delta, M, what):
    """NIGM's profile and backward levels on the grid; ValueError naming `what` if it fails."""
    L, B, kf, kind = nigm_kernel(problem.s, problem.mvc, delta, M, problem.kernel_args)
    if kf >= 0:
        raise ValueError(f"no {what}: NIGM fails under {problem.torque} torque limits at s = {problem.s[kf]:.6f}")
    return L, B


def _prior_knowledge(problem, delta, M):
    """Section 5.1 step 3: the NIGM trajectory under constant torque limits, checked under the
    active ones. Its last part that is feasible and followable is the terminal set; before it,
    each step that is an action of this MDP carries a prior value, positive if it leads to a
    non-violating state, negative if not. Returns (T, kT, prior arrays, info)."""
    base = problem if problem.torque == "constant" else problem.variant(torque="constant")
    L, _ = _nigm_levels(base, delta, M, "prior knowledge")
    ok, state_ok = _pair_ok(L, problem.s, delta, M, problem.kernel_args)
    kT = followable_suffix(L, ok)
    has_action = ok[:kT]
    leads_ok = np.append(state_ok[1:kT], True)       # the step before kT leads onto the terminal set
    sign = np.where(leads_ok, 1, -1)[has_action].astype(np.int64)
    prior = (np.arange(kT)[has_action], L[:kT][has_action], L[1:kT + 1][has_action], sign)
    info = {"prior_violating_states": int(np.sum(~state_ok[:-1])), "prior_outside_range": int(kT - np.sum(has_action))}
    return _terminal(L, kT), int(kT), prior, info


def _braking_curve(problem, delta, M):
    """Without prior knowledge: the final braking curve of NIGM under the active limits, the
    longest suffix of its profile that lies on its backward levels (and is followable)."""
    L, B = _nigm_levels(problem, delta, M, "braking curve")
    ok, _ = _pair_ok(L, problem.s, delta, M, problem.kernel_args)
    kT = followable_suffix(L, ok & (L[:-1] == B[:-1]))
    return _terminal(L, kT), int(kT)


def build_mdp(problem, M, terminal):
    """The grid MDP of `problem` on M levels with terminal set "prior" (section 5.1 step 3),
    "braking" (NIGM's final braking curve) or "none" (only (N-1, 0)). Raises ValueError if the
    NIGM trajectory the terminal set needs does not exist."""
    delta = grid_delta(problem, M)
    empty = np.zeros(0, np.int64)
    prior, info = (empty, empty, empty, empty), {}
    if terminal == "prior":
        T, kT, prior, info = _prior_knowledge(problem, delta, M)
    elif terminal == "braking":
        T, kT = _braking_curve(problem, delta, M)
    elif terminal == "none":
        T, kT = _terminal(np.zeros(problem.N, np.int64), problem.N - 1), problem.N - 1
    else:
        raise ValueError(f"unknown terminal set {terminal!r}; use 'prior', 'braking' or 'none'")
    info = {"levels": M, "delta": delta, "terminal": terminal, "terminal_start": kT, **info}
    return GridMDP(problem.s, delta, M, problem.kernel_args, T, kT, *prior, info)


# --- random numbers: xorshift64*, deterministic in any process -------------------------------
@njit(cache=True)
def rng_new(seed):
    """splitmix64 of the seed, never zero."""
    z = np.uint64(seed) + np.uint64(0x9E3779B97F4A7C15)
    z = (z ^ (z >> np.uint64(30))) * np.uint64(0xBF58476D1CE4E5B9)
    z = (z ^ (z >> np.uint64(27))) * np.uint64(0x94D049BB133111EB)
    z = z ^ (z >> np.uint64(31))
    st = np.empty(1, np.uint64)
    st[0] = z if z != np.uint64(0) else np.uint64(1)
    return st


@njit(cache=True, inline="always")
def rng_uniform(st):
    x = st[0]
    x ^= x >> np.uint64(12)
    x ^= x << np.uint64(25)
    x ^= x >> np.uint64(27)
    st[0] = x
    return float((x * np.uint64(2685821657736338717)) >> np.uint64(11)) * (1.0 / 9007199254740992.0)


@njit(cache=True, inline="always")
def rng_below(st, n):
    return min(int(rng_uniform(st) * n), n - 1)


# --- the sparse Q store ---------------------------------------------------------------------
STATE = np.dtype([("off", np.int32),       # start of the state's block in the pool, -1 = not visited
                  ("lo", np.int32),        # level of its first action
                  ("w", np.int32),         # number of actions (0 = violating state)
                  ("best", np.int32),      # best tried action (index in the block), -1 = none
                  ("untried", np.int32),   # untried actions left
                  ("bestq", np.float32)])  # value of `best`, -inf = none
# One record per state, so a step reads one cache line of summaries. The pool holds one float32
# per action. A stored value is never +0.0: untried actions are the +0.0 entries (Algorithm 1
# starts every Q at zero), a tried action whose value is 0 holds -0.0.


@njit(cache=True)
def store_new(N, M, capacity):
    """Per-state records (N x (M+1), 24 bytes a state) and an empty pool of `capacity` values."""
    S = np.zeros((N, M + 1), STATE)
    for k in range(N):
        for i in range(M + 1):
            S[k, i].off = -1
            S[k, i].best = -1
            S[k, i].bestq = -np.inf
    return S, np.zeros(capacity, np.float32)


@njit(cache=True)
def visit(k, i, mdp, S, Q, used):
    """Allocate state (k, i) on its first visit: its action range and a block of +0.0 (untried)
    values at the end of the pool, which grows by half when full. Returns the pool and its new fill."""
    r = S[k, i]
    if r.off >= 0:
        return Q, used
    s, delta, M, args = mdp
    jlo, jhi = action_range(k, i, s, delta, M, args)
    n = jhi - jlo + 1 if jhi >= jlo else 0
    if used + n > Q.size:
        if used + n > 2**31 - 1:
            raise MemoryError("the Q pool exceeds 2**31 action values")
        grown = np.zeros(min(max(used + n, Q.size + Q.size // 2), 2**31 - 1), np.float32)
        grown[:used] = Q[:used]
        Q = grown
    r.off = used
    r.lo = jlo
    r.w = n
    r.untried = n
    return Q, used + n


@njit(cache=True, inline="always")
def is_tried(q):
    return q != 0.0 or math.copysign(1.0, q) < 0.0


@njit(cache=True)
def set_q(k, i, a, v, S, Q):
    """Q(S, A) <- v for action a of state (k, i), keeping the state's summaries exact."""
    r = S[k, i]
    o = r.off
    if not is_tried(Q[o + a]):
        r.untried -= 1
    Q[o + a] = v if v != 0.0 else -0.0
    v32 = Q[o + a]
    if r.best < 0 or v32 > r.bestq:
        r.best = a
        r.bestq = v32
    elif r.best == a and v32 < r.bestq:       # the best went down: rescan the block
        bq, b = -np.inf, -1
        for x in range(r.w):
            q = Q[o + x]
            if is_tried(q) and q > bq:
                bq, b = q, x
        r.best = b
        r.bestq = bq


@njit(cache=True, inline="always")
def max_q(k, i, S):
    """max_A Q(S, A) over the whole range, untried actions counting as 0 (eq. 15)."""
    r = S[k, i]
    return max(float(r.bestq), 0.0) if r.untried > 0 else float(r.bestq)


@njit(cache=True, inline="always")
def violates(k, i, S, negative_counts):
    """Step 7 at an allocated state: no action, or (IQL/IAVRL) every action negative."""
    r = S[k, i]
    return r.w == 0 or (negative_counts and r.untried == 0 and r.bestq < 0.0)


@njit(cache=True)
def _scan_for(o, n, r, Q, untried):
    """Index of the r-th untried (or, untried = False, non-negative) action of a block."""
    for x in range(n):
        if (not is_tried(Q[o + x])) if untried else Q[o + x] >= 0.0:
            if r == 0:
                return x
            r -= 1
    return -1


@njit(cache=True)
def pick_untried(k, i, S, Q, ties, rng):
    """An untried action (all of them tie at Q = 0): uniformly at random (rejection sampling,
    w / untried draws expected), the lowest or the highest."""
    o, n, u = S[k, i].off, S[k, i].w, S[k, i].untried
    if ties == TIES_LOWEST:
        return _scan_for(o, n, 0, Q, True)
    if ties == TIES_HIGHEST:
        return _scan_for(o, n, u - 1, Q, True)
    for _ in range(4 * n):
        x = rng_below(rng, n)
        if not is_tried(Q[o + x]):
            return x
    return _scan_for(o, n, rng_below(rng, u), Q, True)


@njit(cache=True)
def pick_nonnegative(k, i, S, Q, rng):
    """A uniformly random action with Q >= 0 (step 5: negative actions are neglected); -1 if none."""
    o, n = S[k, i].off, S[k, i].w
    for _ in range(8):
        x = rng_below(rng, n)
        if Q[o + x] >= 0.0:
            return x
    count = 0
    for x in range(n):
        if Q[o + x] >= 0.0:
            count += 1
    return _scan_for(o, n, rng_below(rng, count), Q, False) if count else -1


@njit(cache=True)
def greedy(k, i, S, Q, ties, rng):
    """argmax_A Q(S, A); untried actions are the zeros of the table, so when no tried action is
    positive the maximum is a tie among them, broken by `ties`."""
    if S[k, i].untried > 0 and not S[k, i].bestq > 0.0:
        return pick_untried(k, i, S, Q, ties, rng)
    return S[k, i].best


# --- the grid optimum: backward dynamic programming (methods.md section 7) -------------------
@njit(cache=True)
def grid_dp_kernel(s, delta, M, args, T, kT, minimise_time):
    """Exact optimum of the grid MDP with terminal set T (from kT): V(k, i) = best value of the
    rest of the trajectory from (k, i), for max G (24) or min T (minimise_time). Returns the level
    path (empty if (0, 0) cannot reach the end) and its value."""
    N = s.size
    V = np.full((N, M + 1), -np.inf)
    nxt = np.full((N, M + 1), -1, np.int32)
    W = np.zeros(N)                              # value of following T from k
    for k in range(N - 2, kT - 1, -1):
        W[k] = W[k + 1] + (-2.0 * (s[k + 1] - s[k]) / ((T[k] + T[k + 1]) * delta) if minimise_time else T[k] * delta)
    for k in range(N - 2, -1, -1):
        dk = s[k + 1] - s[k]
        for i in range(0 if k == 0 else 1, 1 if k == 0 else M + 1):   # j >= 1 inside the path
            if k >= kT and i == T[k]:
                V[k, i] = W[k]
                continue
            jlo, jhi = action_range(k, i, s, delta, M, args)
            bv, bj = -np.inf, -1
            t1 = T[k + 1] if k + 1 >= kT else -1
            hit = t1 >= jlo and t1 <= jhi
            if hit:
                bv, bj = W[k + 1] - (2.0 * dk / ((i + t1) * delta) if minimise_time else 0.0), t1
            for j in range(jlo, jhi + 1):
                if hit and (j == t1 or (k >= kT and (i < T[k]) == (j > t1))):
                    continue                     # reaches or crosses T: valued as W[k+1] above
                v = V[k + 1, j]
                if minimise_time and v > -np.inf:
                    v -= 2.0 * dk / ((i + j) * delta)
                if v > bv:
                    bv, bj = v, j
            if bj >= 0:
                V[k, i] = bv + (0.0 if minimise_time else i * delta)
                nxt[k, i] = bj
    L = np.zeros(N, np.int64)
    if V[0, 0] == -np.inf:
        return L[:0], -np.inf
    k = 0
    while k < N - 1 and not (k >= kT and L[k] == T[k]):
        L[k + 1] = nxt[k, L[k]]
        k += 1
    L[k:] = T[k:]
    return L, V[0, 0]


# --- the learning loop shared by q-learning, iql and iavrl -----------------------------------
@njit(cache=True)
def _set_prior(mdp, S, Q, used, prior, reward_factor, penalty_factor):
    """Section 6.1: Q(S_k, A_k) = +reward_factor (sd_k + sd_{k+1}) along the prior trajectory
    where it leads to a non-violating state, -penalty_factor (sd_k + sd_{k+1}) where it does not."""
    s, delta, M, args = mdp
    pk, pi, pj, sign = prior
    for n in range(pk.size):
        k, i = pk[n], pi[n]
        Q, used = visit(k, i, mdp, S, Q, used)
        r = (i + pj[n]) * delta
        set_q(k, i, pj[n] - S[k, i].lo, r * reward_factor if sign[n] > 0 else -r * penalty_factor, S, Q)
    return Q, used


@njit(cache=True)
def _choose(k, i, S, Q, rule, p_explore, explore_among, ties, rng):
    """Step 5: epsilon-greedy over the action range; IAVRL explores only while untried actions remain."""
    if p_explore > 0.0 and (rule != RULE_IAVRL or S[k, i].untried > 0) and rng_uniform(rng) < p_explore:
        if explore_among == EXPLORE_ALL:
            return rng_below(rng, S[k, i].w)
        if explore_among == EXPLORE_UNTRIED and S[k, i].untried > 0:
            return pick_untried(k, i, S, Q, TIES_RANDOM, rng)
        a = pick_nonnegative(k, i, S, Q, rng)
        if a >= 0:
            return a
    return greedy(k, i, S, Q, ties, rng)


@njit(cache=True)
def _episode(mdp, T, kT, S, Q, used, path, rule, p_explore, explore_among, ties, learn, hp, rng):
    """One episode from (0, 0) (steps 4-7). path[k] = level at k (filled up to K). Returns the
    pool, its fill, the outcome (SUCCESS / VIOLATION), K (the last step taken) and its next level."""
    s, delta, M, args = mdp
    alpha, gamma, rho, mu, double_at_K, success_bonus = hp
    negative_counts = rule != RULE_Q_LEARNING
    k, i = 0, 0
    while True:
        path[k] = i
        a = _choose(k, i, S, Q, rule, p_explore, explore_among, ties, rng)
        jlo = S[k, i].lo
        j = jlo + a
        if hits_terminal(k, i, j, jlo, jlo + S[k, i].w - 1, T, kT):
            outcome = SUCCESS
            break
        if S[k + 1, j].off < 0:
            Q, used = visit(k + 1, j, mdp, S, Q, used)
        if violates(k + 1, j, S, negative_counts):
            outcome = VIOLATION
            break
        if learn and rule != RULE_IAVRL:       # eq. (15) with the reward of (23)
            q = Q[S[k, i].off + a]
            set_q(k, i, a, q + alpha * ((i + j) * delta + gamma * max_q(k + 1, j, S) - q), S, Q)
        k, i = k + 1, j
    if learn:
        R = (i + j) * delta if outcome == SUCCESS else -mu * (i + j) * delta
        if rule != RULE_IAVRL:                 # eq. (15), terminal or violating next state: no future
            q = Q[S[k, i].off + a]
            set_q(k, i, a, q + alpha * (R - q), S, Q)
        else:                                  # eq. (25) for every step of the episode
            discounted = R                     # rho^(K-m) R_{K+1}, m from K down to 0
            for m in range(k, -1, -1):
                im = path[m]
                jm = path[m + 1] if m < k else j
                v = (im + jm) * delta
                if outcome == VIOLATION:
                    # k = K: R_{K+1} once (the penalty), or R_{K+1} + rho^0 R_{K+1} (double_at_K)
                    v = R * (2.0 if double_at_K else 1.0) if m == k else v + discounted
                elif success_bonus and m < k:  # success: R_{k+1}, or + rho^(K-k) R_{K+1} (the final reward)
                    v += discounted
                discounted *= rho
                set_q(m, im, jm - S[m, im].lo, v, S, Q)
    return Q, used, outcome, k


@njit(cache=True)
def _profile(path, K, T, out):
    """Levels of a successful episode: the agent's up to K, then the terminal set (snapped)."""
    out[:K + 1] = path[:K + 1]
    out[K + 1:] = T[K + 1:]
    return np.sum(out)


@njit(cache=True)
def _fully_tried(path, K, S):
    for m in range(K + 1):
        if S[m, path[m]].untried > 0:
            return False
    return True


@njit(cache=True)
def after_exploitation(conv_rule, ep, ret, best, same, run_start, last):
    """Step 9 bookkeeping of one exploitation of return `ret` (-1: it violated). Returns
    (best, same, run_start, last): `same` counts exploitations in a row that did not beat the best
    (CONV_NO_BETTER) or did not change the return (otherwise); run_start is where that run began."""
    if conv_rule == CONV_NO_BETTER and ret > best:
        return ret, 0, ep, ret
    if conv_rule != CONV_NO_BETTER and (ret < 0 or ret != last):
        return best, 0, ep, ret
    return best, same + 1, run_start, ret


@njit(cache=True)
def is_converged(conv_rule, ret, path, K, S, have, patience, same):
    """Step 9: the fixed point (no untried action left on a successful exploitation path) or
    `patience` exploitations in a row without change / without a better return."""
    if conv_rule == CONV_FIXED_POINT:
        return ret >= 0 and _fully_tried(path, K, S)
    return have and patience > 0 and same >= patience


@njit(cache=True)
def visited_states(S):
    n = 0
    for k in range(S.shape[0]):
        for i in range(S.shape[1]):
            n += S[k, i].off >= 0
    return n


@njit(cache=True)
def learn_kernel(mdp, T, kT, prior, reward_factor, penalty_factor, rule, p_explore, explore_among, ties, hp,
                 exploit_every, exploit_learns, conv_rule, patience, max_episodes, seed, capacity):
    """Steps 4-9 for max_episodes exploration episodes, each successful one (or every one if
    exploit_every) followed by an exploitation with epsilon = 0 (step 8) whose return is recorded.
    Converged (step 9, "the return is no longer updated") by conv_rule: CONV_UNCHANGED, the
    exploitation return has not changed for `patience` exploitations in a row; CONV_NO_BETTER, no
    exploitation has beaten the best return for `patience` exploitations; CONV_FIXED_POINT (IAVRL),
    no state of a successful exploitation has an untried action left: IAVRL then explores nowhere
    on that path, every later episode repeats it and the return can no longer change. The
    convergence episode is the one whose exploitation gave the final return (unchanged) or the best
    one (no-better).

    Returns (levels, have_profile, first_success, convergence_episode, episodes, curve episodes,
    curve returns [levels sum, -1 = failed exploitation], pool fill, pool size, states visited)."""
    s, delta, M, args = mdp
    N = s.size
    rng = rng_new(seed)
    S, Q = store_new(N, M, capacity)
    Q, used = visit(0, 0, mdp, S, Q, 0)
    Q, used = _set_prior(mdp, S, Q, used, prior, reward_factor, penalty_factor)
    path = np.zeros(N, np.int64)
    levels = np.zeros(N, np.int64)
    trial = np.zeros(N, np.int64)
    curve_ep = np.zeros(max_episodes, np.int64)
    curve_ret = np.zeros(max_episodes, np.int64)
    n_curve, first, conv, have, same, last, best, run_start = 0, -1, -1, False, 0, -2, -1, 0
    if kT == 0:                                # the start state is terminal: the whole trajectory is T
        levels[:] = T
        return levels, True, 1, 1, 1, curve_ep[:0], curve_ret[:0], used, Q.size, 1
    if violates(0, 0, S, rule != RULE_Q_LEARNING):
        return levels, False, -1, -1, 0, curve_ep[:0], curve_ret[:0], used, Q.size, 1
    ep = 0
    while ep < max_episodes:
        ep += 1
        Q, used, outcome, K = _episode(mdp, T, kT, S, Q, used, path, rule, p_explore, explore_among, ties,
                                       True, hp, rng)
        if outcome == SUCCESS:
            if first < 0:
                first = ep
            if not have:                       # fallback profile until an exploitation succeeds
                _profile(path, K, T, levels)
        if not (outcome == SUCCESS or exploit_every):
            continue
        Q, used, outcome, K = _episode(mdp, T, kT, S, Q, used, path, rule, 0.0, explore_among, ties,
                                       exploit_learns, hp, rng)
        ret = _profile(path, K, T, trial) if outcome == SUCCESS else -1
        curve_ep[n_curve] = ep
        curve_ret[n_curve] = ret
        n_curve += 1
        best, same, run_start, last = after_exploitation(conv_rule, ep, ret, best, same, run_start, last)
        if ret >= 0:
            levels[:] = trial
            have = True
        if is_converged(conv_rule, ret, path, K, S, have, patience, same):
            conv = run_start
            break
    return (levels, have or first > 0, first, conv, ep, curve_ep[:n_curve], curve_ret[:n_curve], used, Q.size,
            visited_states(S))


# --- the solver face shared by the learners ----------------------------------------------------
@dataclass
class LearnerSettings(Settings):
    """Settings every grid learner has; the paper's values (section 6.1) as defaults."""
    levels: int = 2000               # M, sd levels (section 4.12; the paper's grids 500, 1000, 1500, 2000)
    prior: bool = True               # step 3: prior knowledge (NIGM under constant torque) and its terminal set;
                                     # false = NIGM's braking curve
    max_episodes: int = 500_000      # section 6.1
    epsilon: float = 0.4             # "greed factor" of epsilon-greedy (section 6.1)
    epsilon_means: str = "explore"   # reading of 0.4: "explore" = P(random action), "greedy" = P(greedy action)
    ties: str = "random"             # argmax ties among untried (Q = 0) actions: "random" (section 3), "lowest",
                                     # "highest"
    mu: float = 1.25                 # penalty factor of (23) (section 6.1)
    prior_reward: float = 25.0       # prior Q = +25 (sd_k + sd_{k+1}) within constraints (section 6.1)
    prior_penalty: float = 25.0      # prior Q = -25 (sd_k + sd_{k+1}) out of constraints (section 6.1)
    exploit_after: str = "success"   # step 8: exploitation after each "success"ful exploration (step 6), or after
                                     # "every" episode
    exploit_learns: bool = False     # whether the epsilon = 0 exploitation of step 8 also updates Q
    convergence: str = "unchanged"   # step 9 "return no longer updated": "unchanged" (the same return) or "no-better"
                                     # (no new best)
    patience: int = 1000             # step 9: ... for this many exploitations in a row (0 = never converge)


_CHOICES = {"epsilon_means": ("explore", "greedy"), "ties": ("random", "lowest", "highest"),
            "exploit_after": ("success", "every"), "explore_among": ("untried", "non-negative"),
            "violation_step": ("penalty", "double"), "success_update": ("reward", "final-reward")}
CONVERGENCE = {"unchanged": CONV_UNCHANGED, "no-better": CONV_NO_BETTER, "fixed-point": CONV_FIXED_POINT}


class GridLearner(Solver):
    """A registered learner sets name, summary, Settings and `rule`; `hyper()` maps its settings to
    (alpha, gamma, rho, double_at_K, success_bonus), `explore_among()` its exploration set and
    `convergence_tests` the step-9 tests it accepts."""
    convergence_tests = ("unchanged", "no-better")
    capabilities = LEARNER_CAPABILITIES
    rule = RULE_IQL

    @classmethod
    def choices(cls) -> dict:
        names = {f.name for f in dataclasses.fields(cls.Settings)}
        return {**{k: v for k, v in _CHOICES.items() if k in names}, "convergence": cls.convergence_tests,
                **cls.setting_choices}

    def hyper(self, st):
        return st.alpha, st.gamma, 0.0, False, False

    def explore_among(self, st):
        return EXPLORE_NONNEGATIVE

    def solve(self, problem) -> Solution:
        st = self.settings
        bad = invalid_settings(self, problem)
        if bad is not None:
            return bad
        t0 = time.perf_counter()
        bad = unposable(self.name, problem)   # computes the MVC, counted in the build time
        if bad is not None:
            return bad
        try:
            mdp = build_mdp(problem, int(st.levels), "prior" if st.prior else "braking")
        except ValueError as exc:
            return failed(self.name, problem, "failed", str(exc), build_time=time.perf_counter() - t0)
        t1 = time.perf_counter()
        p_explore = st.epsilon if st.epsilon_means == "explore" else 1.0 - st.epsilon
        out = self.learn(st, mdp, p_explore)
        t2 = time.perf_counter()
        return self._solution(problem, mdp, out, t1 - t0, t2 - t1)

    def learn(self, st, mdp, p_explore):
        """Steps 4-9 in the compiled kernel (a learner with another loop overrides this)."""
        alpha, gamma, rho, double_at_K, success_bonus = self.hyper(st)
        return learn_kernel((mdp.s, mdp.delta, mdp.M, mdp.args), mdp.T, mdp.kT,
                            (mdp.prior_k, mdp.prior_i, mdp.prior_j, mdp.prior_sign),
                            float(st.prior_reward), float(st.prior_penalty), self.rule, p_explore,
                            self.explore_among(st), _CHOICES["ties"].index(st.ties),
                            (float(alpha), float(gamma), float(rho), float(st.mu), bool(double_at_K), bool(success_bonus)),
                            st.exploit_after == "every", bool(st.exploit_learns), CONVERGENCE[st.convergence],
                            int(st.patience), int(st.max_episodes), int(st.seed), INITIAL_POOL)

    def _solution(self, problem, mdp, out, build_time, solve_time):
        levels, have, first, conv, episodes, cep, cret, used, capacity, visited = out
        M, N = mdp.M, problem.N
        curve_ret = np.where(cret >= 0, cret * mdp.delta, np.nan)
        extras = {**mdp.info,
                  "first_success_episode": int(first) if first > 0 else None,
                  "converged": bool(conv > 0), "convergence_episode": int(conv) if conv > 0 else None,
                  "episodes": int(episodes), "learning_curve": (cep, curve_ret),
                  "q_entries": int(used), "states_visited": int(visited),
                  "q_bytes": int(capacity) * BYTES_PER_ENTRY, "summary_bytes": N * (M + 1) * BYTES_PER_STATE}
        if not have:
            return failed(self.name, problem, "failed", f"no successful episode in {episodes} episodes",
                          build_time=build_time, solve_time=solve_time, extras=extras)
        extras["level_path"] = levels
        return Solution(self.name, problem.s.copy(), levels * mdp.delta, "feasible", build_time=build_time,
                        solve_time=solve_time, exact=True, extras=extras)
