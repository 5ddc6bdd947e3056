"""The N x M grid MDP shared by the grid learners (q-learning, iql, iavrl, iavrl-plus) and grid-dp:
action range, terminal set, prior knowledge, Q store, random numbers (the learning loop: _learn.py).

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
feasible part of the NIGM trajectory under constant torque limits checked under the active limits
(terminal_test "actions"; "states", the step-3 text read literally, needs only its states feasible);
without, the final braking curve of NIGM under the active limits. A step (k, i) -> (k+1, j)
reaches it when j = T_{k+1}; it crosses it when (k, i) and (k+1, j) lie on opposite sides of
T_k, T_{k+1} (k >= kT). Either ends the episode successfully, provided T_{k+1} is itself inside
the range of (k, i): the episode's trajectory is then (k, i), (k+1, T_{k+1}), ..., (N-1, 0),
feasible on the grid by construction (methods.md section 8, first pitfall).

Q store (methods.md section 8, pitfalls 3-4): states are allocated on first visit; each owns a
contiguous block of float32 values, one per action of its range, in a pool that the learning loop
grows by half between chunks of episodes (`grown`, `headroom`; never a dense N x M x M table).
Per-state summaries kept up to date by `set_q`: the best tried action and its value, the number of
untried actions (a value of 0 = untried, Algorithm 1) and of actions with Q >= 0."""

import math
import time
from collections import namedtuple
from dataclasses import dataclass

import numpy as np
from numba import njit

from ..problem.bounds import accel_bounds_arrays, far_ok
from ._levels import RANGE_TOL, grid_delta, level_floor
from .base import Capabilities, failed
from .nigm import nigm_kernel   # the prior knowledge of section 5.1 step 3 is NIGM's profile

BYTES_PER_ENTRY = 4    # one float32 per action of a visited state (the tried flag is its bit pattern)
BYTES_PER_STATE = 28   # the dense per-state record of `store_new` (STATE)
INITIAL_POOL = 1 << 20  # action values allocated at start (at least 4 episodes' worth, `headroom`); grown by half

ONGOING, SUCCESS, VIOLATION = 0, 1, 2          # the outcome of a step (`transition`) or an episode
TIES_RANDOM, TIES_LOWEST, TIES_HIGHEST = 0, 1, 2
TIES = ("random", "lowest", "highest")        # the `ties` settings, in the order of the constants
TERMINAL_TESTS = ("actions", "states")        # the `terminal_test` settings (section 5.1 step 3)
PRIOR_ACTIONS = ("trajectory", "positive", "none")   # the `prior_actions` settings (section 5.1 step 3, 6.1)
PRIOR_LIMITS = ("constant", "active")              # the `prior_limits` settings (section 5.1 step 3)


@dataclass(frozen=True)
class PriorReading:
    """How section 5.1 step 3's prior knowledge is read (docs/rl-readings.md, with the measured
    effect of each): `test` of its terminal set ("actions" / "states"); which `actions` get a prior
    Q value: every action step of the NIGM trajectory before the terminal set, + or - ("trajectory",
    the paper's 6.1 text), only its + ones ("positive"), or none (the terminal set alone); the
    `limits` NIGM plans under ("constant": the text, "the NIGM trajectory under constant torque
    limits"; "active": the problem's own); `levels`, the grid NIGM plans on (0 = the learner's M;
    else its own, its profile floored onto the learner's levels)."""
    test: str = "actions"
    actions: str = "trajectory"
    limits: str = "constant"
    levels: int = 0

Grid = namedtuple("Grid", "s delta M args T kT")
# The grid MDP as the kernels see it: points s, level spacing delta, levels 0..M, the problem's
# kernel arrays (problem.kernel_args), terminal levels T (-1 before kT) and the first point kT of
# the terminal set.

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

    @property
    def grid(self) -> Grid:
        return Grid(self.s, self.delta, self.M, self.args, self.T, self.kT)

    @property
    def prior(self) -> tuple:
        return self.prior_k, self.prior_i, self.prior_j, self.prior_sign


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


def _prior_knowledge(problem, delta, M, reading=PriorReading()):
    """Section 5.1 step 3: the NIGM trajectory under constant torque limits, checked under the
    active ones. Its last part "that does not violate constraints" is the terminal set: with
    test = "actions" (the default) the longest suffix whose every step is an action of this MDP
    (so a success snapped onto it is feasible on the grid); with test = "states", the step-3 text
    read literally, the longest suffix whose every STATE has a non-empty u-interval (19)-(20),
    whose steps need not be actions (`terminal_non_actions` counts those that are not). Before it,
    each step that is an action carries a prior value, positive if it leads to a non-violating
    state, negative if not. `reading` (PriorReading) gives the other readings. Returns (T, kT,
    prior arrays, info)."""
    limits = "constant" if reading.limits == "constant" else problem.torque
    base = problem if problem.torque == limits else problem.variant(torque=limits)
    if reading.levels == 1:
        raise ValueError("prior_levels = 1: NIGM needs at least 2 levels (0 = the learner's own grid)")
    if reading.levels in (0, M):
        L, _ = _nigm_levels(base, delta, M, "prior knowledge")
    else:   # NIGM on its own grid, floored onto ours
        own = grid_delta(base, reading.levels)
        L, _ = _nigm_levels(base, own, reading.levels, "prior knowledge")
        L = np.minimum(np.floor(L * own / delta + 1e-9), M).astype(np.int64)
    ok, state_ok = pair_ok(L, problem.s, delta, M, problem.kernel_args)
    kT = followable_suffix(L, ok if reading.test == "actions" else state_ok[:-1])
    has_action = ok[:kT]
    leads_ok = np.append(state_ok[1:kT], True)       # the step before kT leads onto the terminal set
    sign = np.where(leads_ok, 1, -1)[has_action].astype(np.int64)
    prior = (np.arange(kT)[has_action], L[:kT][has_action], L[1:kT + 1][has_action], sign)
    keep = {"trajectory": np.ones(sign.size, np.bool_), "positive": sign > 0,
            "none": np.zeros(sign.size, np.bool_)}[reading.actions]
    prior = tuple(np.ascontiguousarray(a[keep]) for a in prior)
    info = {"prior_violating_states": int(np.sum(~state_ok[:-1])), "prior_outside_range": int(kT - np.sum(has_action)),
            "terminal_non_actions": int(np.sum(~ok[kT:]))}
    return _terminal(L, kT), int(kT), prior, info


def _braking_curve(problem, delta, M):
    """Without prior knowledge: the final braking curve of NIGM under the active limits, the
    longest suffix of its profile that lies on its backward levels (and is followable)."""
    L, B = _nigm_levels(problem, delta, M, "braking curve")
    ok, _ = pair_ok(L, problem.s, delta, M, problem.kernel_args)
    kT = followable_suffix(L, ok & (L[:-1] == B[:-1]))
    return _terminal(L, kT), int(kT)


def build_mdp(problem, M, terminal, reading=PriorReading()):
    """The grid MDP of `problem` on M levels with terminal set "prior" (section 5.1 step 3, read
    by `reading`: PriorReading), "braking" (NIGM's final braking curve) or "none" (only (N-1, 0)).
    Raises ValueError if the NIGM trajectory the terminal set needs does not exist."""
    delta = grid_delta(problem, M)
    empty = np.zeros(0, np.int64)
    prior, info = (empty, empty, empty, empty), {}
    if terminal == "prior":
        T, kT, prior, info = _prior_knowledge(problem, delta, M, reading)
    elif terminal == "braking":
        T, kT = _braking_curve(problem, delta, M)
    elif terminal == "none":
        T, kT = _terminal(np.zeros(problem.N, np.int64), problem.N - 1), problem.N - 1
    else:
        raise ValueError(f"unknown terminal set {terminal!r}; use 'prior', 'braking' or 'none'")
    info = {"levels": M, "delta": delta, "terminal": terminal, "terminal_start": kT, **info}
    return GridMDP(problem.s, delta, M, problem.kernel_args, T, kT, *prior, info)


def posed_mdp(solver, problem, terminal, reading=PriorReading()):
    """How every grid solver's _solve starts (after the template's checks, Solver.solve): the grid
    MDP on `levels` levels. Returns (mdp, t0), t0 the start of the build time, or (a failed
    Solution, None)."""
    t0 = time.perf_counter()
    try:
        return build_mdp(problem, int(solver.settings.levels), terminal, reading), t0
    except ValueError as exc:
        return failed(solver.name, problem, "failed", str(exc), build_time=time.perf_counter() - t0), None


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
                  ("nonneg", np.int32),    # actions with Q >= 0 (the untried ones included)
                  ("bestq", np.float32)])  # value of `best`, -inf = none
# One record per state, so a step reads one cache line of summaries. The pool holds one float32
# per action. A stored value is never +0.0: untried actions are the +0.0 entries (Algorithm 1
# starts every Q at zero), a tried action whose value is 0 holds -0.0.


@njit(cache=True)
def store_new(N, M, capacity):
    """Per-state records (N x (M+1), 28 bytes a state) and an empty pool of `capacity` values."""
    S = np.zeros((N, M + 1), STATE)
    for k in range(N):
        for i in range(M + 1):
            S[k, i].off = -1
            S[k, i].best = -1
            S[k, i].bestq = -np.inf
    return S, np.zeros(capacity, np.float32)


@njit(cache=True)
def headroom(N, M):
    """Action values two episodes (an exploration and its exploitation) can at most allocate: every
    state of both new, each with M + 1 actions. The learning loop starts an episode only with this
    much free pool, so `visit` never has to grow it (the driver does, between chunks)."""
    return 2 * N * (M + 1)


@njit(cache=True)
def visit(k, i, g, S, Q, fill):
    """Allocate state (k, i) on its first visit: its action range and a block of +0.0 (untried)
    values at fill[0], the end of the pool (which has `headroom` free when an episode starts)."""
    r = S[k, i]
    if r.off >= 0:
        return
    jlo, jhi = action_range(k, i, g.s, g.delta, g.M, g.args)
    n = jhi - jlo + 1 if jhi >= jlo else 0
    r.off = fill[0]
    r.lo = jlo
    r.w = n
    r.untried = n
    r.nonneg = n
    fill[0] += n


def grown(Q, fill, need):
    """The pool with at least `need` free values: Q itself, or a copy grown by half (or to fit)."""
    if Q.size - fill >= need:
        return Q
    size = max(fill + need, Q.size + Q.size // 2)
    if size > 2**31 - 1:
        raise MemoryError("the Q pool exceeds 2**31 action values")
    out = np.zeros(size, np.float32)
    out[:fill] = Q[:fill]
    return out


@njit(cache=True, inline="always")
def is_tried(q):
    return q != 0.0 or math.copysign(1.0, q) < 0.0


@njit(cache=True)
def _best_of(o, n, Q):
    """(index, value) of the first largest tried value of a block, (-1, -inf) if none is tried.
    Untried values are +0.0, so a largest value above 0 is tried and one below 0 means all are:
    one plain (vectorisable) pass for the maximum, one for its first index; only a maximum of
    exactly 0 needs the tried test."""
    m = -np.inf
    for x in range(n):
        m = max(m, Q[o + x])
    if m != 0.0:
        for x in range(n):
            if Q[o + x] == m:
                return x, m
    bq, b = -np.inf, -1
    for x in range(n):
        q = Q[o + x]
        if is_tried(q) and q > bq:
            bq, b = q, x
    return b, bq


@njit(cache=True, inline="always")
def set_q(k, i, a, v, S, Q):
    """Q(S, A) <- v for action a of state (k, i), keeping the state's summaries exact."""
    r = S[k, i]
    o = r.off
    old = Q[o + a]
    if not is_tried(old):
        r.untried -= 1
    Q[o + a] = v if v != 0.0 else -0.0
    v32 = Q[o + a]
    r.nonneg += (v32 >= 0.0) - (old >= 0.0)
    if r.best < 0 or v32 > r.bestq:
        r.best = a
        r.bestq = v32
    elif r.best == a and v32 < r.bestq:       # the best went down: rescan the block
        r.best, r.bestq = _best_of(o, r.w, Q)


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


@njit(cache=True, inline="always")
def transition(k, i, a, g, S, Q, fill, negative_counts):
    """Steps 6-7 for action a of an allocated state (k, i): (j, outcome), j the next level and the
    outcome SUCCESS if the step reaches or crosses the terminal set, VIOLATION if the next state
    violates (`violates`; it is allocated on its first visit), else ONGOING."""
    jlo = S[k, i].lo
    j = jlo + a
    if hits_terminal(k, i, j, jlo, jlo + S[k, i].w - 1, g.T, g.kT):
        return j, SUCCESS
    if S[k + 1, j].off < 0:
        visit(k + 1, j, g, S, Q, fill)
    if violates(k + 1, j, S, negative_counts):
        return j, VIOLATION
    return j, ONGOING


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
    """An untried action (all of them tie at Q = 0): the lowest, the highest, or (TIES_RANDOM)
    uniformly at random (rejection sampling, w / untried draws expected)."""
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
    """A uniformly random action with Q >= 0 (step 5: negative actions are neglected); -1 if none.
    Rejection sampling while at least half the actions qualify (at most 2 draws expected), else
    the r-th qualifying action of the block for one uniform r (the record counts them)."""
    o, n, c = S[k, i].off, S[k, i].w, S[k, i].nonneg
    if c <= 0:
        return -1
    if 2 * c >= n:
        for _ in range(64):
            x = rng_below(rng, n)
            if Q[o + x] >= 0.0:
                return x
    return _scan_for(o, n, rng_below(rng, c), Q, False)


@njit(cache=True, inline="always")
def greedy(k, i, S, Q, ties, rng):
    """argmax_A Q(S, A); untried actions are the zeros of the table, so when no tried action is
    positive the maximum is a tie among them, broken by `ties`. With TIES_LOWEST or TIES_HIGHEST
    (always at epsilon = 0, the exploitation of step 8) it draws no random number."""
    if S[k, i].untried > 0 and not S[k, i].bestq > 0.0:
        return pick_untried(k, i, S, Q, ties, rng)
    return S[k, i].best


@njit(cache=True)
def profile(path, K, T, out):
    """Levels of a successful episode into `out`: the agent's up to K, then the terminal set (from
    K + 1, snapped); returns their sum (the return (24) in levels)."""
    total = 0
    for k in range(out.size):               # (loops, not slices: a slice copy needs numba's allocator)
        out[k] = path[k] if k <= K else T[k]
        total += out[k]
    return total


@njit(cache=True)
def visited_states(S):
    n = 0
    for k in range(S.shape[0]):
        for i in range(S.shape[1]):
            n += S[k, i].off >= 0
    return n


@njit(cache=True)
def set_prior(g, S, Q, fill, prior, reward_factor, penalty_factor):
    """Section 6.1: Q(S_k, A_k) = +reward_factor (sd_k + sd_{k+1}) along the prior trajectory
    where it leads to a non-violating state, -penalty_factor (sd_k + sd_{k+1}) where it does not."""
    pk, pi, pj, sign = prior
    for n in range(pk.size):
        k, i = pk[n], pi[n]
        visit(k, i, g, S, Q, fill)
        r = (i + pj[n]) * g.delta
        set_q(k, i, pj[n] - S[k, i].lo, r * reward_factor if sign[n] > 0 else -r * penalty_factor, S, Q)
