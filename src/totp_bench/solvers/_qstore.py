"""The Q table of the grid learners and the action choice on it (paper section 3, Algorithm 1's Q
table, all values starting at 0; section 5.1 steps 5-7; the prior values of section 6.1), and the
step of an episode on it (`transition`: steps 6-7).

Q store (methods.md section 8, pitfalls 3-4): states are allocated on first visit (`visit`); each
owns a contiguous block of float32 values, one per action of its range (section 4.2,
`_actions.action_range`), in a pool that the learning loop grows by half between chunks of
episodes (`grown`, `headroom`; never a dense N x M x M table). Per-state summaries kept up to date
by `set_q`: the best tried action and its value, the number of untried actions (a value of 0 =
untried, Algorithm 1) and of actions with Q >= 0, so that max_A Q (15), the greedy choice, step
5's neglect of negative actions and step 7's "every action negative" read a record, not a block.
Random draws: `_rng`."""

import math

import numpy as np
from numba import njit

from ._actions import action_range
from ._mdp import hits_terminal
from ._rng import rng_below

BYTES_PER_ENTRY = 4    # one float32 per action of a visited state (the tried flag is its bit pattern)
BYTES_PER_STATE = 28   # the dense per-state record of `store_new` (STATE)
INITIAL_POOL = 1 << 20  # action values allocated at start (at least 4 episodes' worth, `headroom`); grown by half

ONGOING, SUCCESS, VIOLATION = 0, 1, 2          # the outcome of a step (`transition`) or an episode
TIES_RANDOM, TIES_LOWEST, TIES_HIGHEST = 0, 1, 2
TIES = ("random", "lowest", "highest")        # the `ties` settings, in the order of the constants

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
