"""The learning loop of the grid learners (q-learning, iql, iavrl, iavrl-plus) in numba: the
bookkeeping of steps 4, 6, 8 and 9 of paper section 5.1 around each algorithm's own episode (steps
5-7 and its update, in its file), the record of a run, and the step-9 test. `_kernels.kernels`
makes each learner's kernels of the loop below; `_learn.GridLearner` runs them.

    for each exploration episode (step 4, up to max_episodes):        # next_episode
        outcome = episode(explore)                 # steps 5-7 and the update (the learner's)
        if exploit_now(outcome):                   # step 6 -> step 8 (or after every episode): explored
            outcome = episode(epsilon = 0)         # step 8: the greedy policy, deterministic
            ret = exploited(outcome)               # its return (24), -1 if it violates
            if converged(ret): stop                # step 9 (`converged`: the `convergence` setting)

When the loop ends, one more exploitation of the final Q is the run's result ("the policy it ends
with", `finished`)."""

from collections import namedtuple

import numpy as np
from numba import njit

from ._mdp import profile
from ._qstore import SUCCESS, headroom, set_prior, violates, visit
from ._rng import rng_new

CONV_UNCHANGED, CONV_NO_BETTER, CONV_FIXED_POINT = 0, 1, 2
CONVERGENCE = {"unchanged": CONV_UNCHANGED, "no-better": CONV_NO_BETTER, "fixed-point": CONV_FIXED_POINT}
# why a run stopped (RUN.stop)
RUNNING, CONVERGED, MAX_EPISODES, POOL_FULL, START_TERMINAL, START_VIOLATES = 0, 1, 2, 3, 4, 5

Loop = namedtuple("Loop", "exploit_every exploit_learns convergence patience max_episodes negative_counts")
# The loop's settings: exploit after every episode (else after each success), whether the
# exploitation learns, the step-9 test (CONV_*) and its patience, the episode budget, and whether
# "every action negative" makes a state violate (iql, iavrl; not q-learning).

RUN = np.dtype([(name, np.int64) for name in (
    "episode",       # exploration episodes run
    "stop",          # RUNNING or why the loop stopped
    "first",         # first successful exploration episode, -1 = none yet
    "K",             # last step of the latest episode or exploitation (its outcome in `outcome`)
    "outcome",       # SUCCESS / VIOLATION of the latest episode
    "last",          # return of the latest exploitation, -1 = it violated, -2 = none yet
    "same",          # exploitations in a row without change (unchanged) or without a new best (no-better)
    "run_start",     # episode of the exploitation that began that run: the convergence episode
    "best",          # best feasible exploitation return, -1 = none
    "best_episode",  # its episode
    "since_best",    # exploitations since the first one with the best return
    "n_curve",       # exploitations recorded
    "steps",         # steps taken by all episodes, exploitations included
)])

Run = namedtuple("Run", "rec fill path trial levels best_levels curve_ep curve_ret rng")
# The state of a run between chunks: the RUN record (rec[0]), the latest episode's levels (path),
# the levels of the latest feasible exploitation (levels) and of the best one (best_levels), the
# learning curve (exploration episode, exploitation return in levels or -1), the random stream;
# fill[0] = the values used in the Q pool.


def new_run(N, max_episodes, seed):
    rec = np.zeros(1, RUN)
    for f, v in (("first", -1), ("last", -2), ("best", -1), ("best_episode", -1)):
        rec[0][f] = v
    levels = [np.zeros(N, np.int64) for _ in range(4)]          # path, trial, levels, best_levels
    curve = [np.zeros(max_episodes + 1, np.int64) for _ in range(2)]
    return Run(rec, np.zeros(1, np.int64), *levels, *curve, rng_new(seed))


# --- the bookkeeping of steps 4, 6, 8 and 9 (numba) -------------------------------------------
@njit(cache=True, inline="always")
def copy_into(dst, src):
    """dst[:] = src as a loop (a slice copy needs numba's allocator)."""
    for k in range(dst.size):
        dst[k] = src[k]


@njit(cache=True)
def next_episode(run, loop, g, Q):
    """Step 4: may another exploration episode start? No when the budget is spent or when the pool
    lacks the headroom of one exploration and its exploitation (the driver grows it)."""
    r = run.rec[0]
    if r.stop != RUNNING:
        return False
    if r.episode >= loop.max_episodes:
        r.stop = MAX_EPISODES
        return False
    if Q.size - run.fill[0] < headroom(g.s.size, g.M):
        r.stop = POOL_FULL
        return False
    r.episode += 1
    return True


@njit(cache=True)
def explored(run, loop, outcome, K):
    """After an exploration episode: record it; True if the exploitation of step 8 follows (after a
    success, step 6, or after every episode)."""
    r = run.rec[0]
    r.outcome, r.K = outcome, K
    r.steps += K + 1
    if outcome == SUCCESS and r.first < 0:
        r.first = r.episode
    return outcome == SUCCESS or loop.exploit_every


@njit(cache=True)
def _keep(run, g, outcome, K):
    """An exploitation's outcome: its return (24) in levels (-1 if it violated) and, if feasible,
    its profile as the latest feasible one and, if better, the best."""
    r = run.rec[0]
    r.outcome, r.K = outcome, K
    r.steps += K + 1
    ret = profile(run.path, K, g.T, run.trial) if outcome == SUCCESS else -1
    if ret >= 0:
        copy_into(run.levels, run.trial)
        if ret > r.best:
            r.best, r.best_episode, r.since_best = ret, r.episode, 0
            copy_into(run.best_levels, run.trial)
    return ret


@njit(cache=True)
def exploited(run, g, outcome, K):
    """After the exploitation of step 8 (`_keep`): its return on the learning curve, and the runs
    of step 9: `same` counts the exploitations in a row with the same return (as `last`),
    `run_start` where that run began, `since_best` those since the best."""
    r = run.rec[0]
    best = r.best
    ret = _keep(run, g, outcome, K)
    run.curve_ep[r.n_curve] = r.episode
    run.curve_ret[r.n_curve] = ret
    r.n_curve += 1
    if r.best == best:
        r.since_best += 1
    if ret >= 0 and ret == r.last:
        r.same += 1
    else:
        r.same, r.run_start = 0, r.episode
    r.last = ret
    return ret


@njit(cache=True)
def window_passed(run, loop):
    """Step 9, "until the return is no longer updated", over a window of `patience` exploitations:
    CONV_UNCHANGED, the feasible return has not changed for `patience` exploitations in a row;
    CONV_NO_BETTER, no exploitation has beaten the best return for `patience` exploitations and the
    latest one is feasible (so the policy the run ends with is; the convergence episode is the best
    one's)."""
    r = run.rec[0]
    if loop.patience <= 0 or r.best < 0:
        return False
    if loop.convergence == CONV_NO_BETTER:
        if r.since_best >= loop.patience and r.last >= 0:
            r.run_start = r.best_episode
            return True
        return False
    return r.same >= loop.patience


@njit(cache=True)
def finished(run, g, outcome, K):
    """After the final exploitation (the policy the run ends with, `_keep`): its outcome and, if it
    is feasible, its profile as the run's result; a point of the learning curve at the last episode."""
    r = run.rec[0]
    ret = _keep(run, g, outcome, K)
    if r.n_curve == 0 or run.curve_ep[r.n_curve - 1] != r.episode:
        r.n_curve += 1
    run.curve_ep[r.n_curve - 1] = r.episode    # (at the episode of the last exploitation: replaces it, the
    run.curve_ret[r.n_curve - 1] = ret         # same unless that exploitation learned)


@njit(cache=True)
def stop_converged(run):
    run.rec[0].stop = CONVERGED


@njit(cache=True)
def begin(run, loop, g, S, Q, prior, reward_factor, penalty_factor):
    """Before the first episode: the start state and the prior knowledge (section 6.1). Stops the
    run at once when the start state is terminal (the whole trajectory is the terminal set) or
    violates."""
    r = run.rec[0]
    visit(0, 0, g, S, Q, run.fill)
    set_prior(g, S, Q, run.fill, prior, reward_factor, penalty_factor)
    if g.kT == 0:
        copy_into(run.levels, g.T)
        copy_into(run.best_levels, g.T)
        r.first, r.run_start, r.best, r.best_episode, r.last = 1, 1, np.sum(g.T), 1, np.sum(g.T)
        r.stop = START_TERMINAL
    elif violates(0, 0, S, loop.negative_counts):
        r.stop = START_VIOLATES


@njit(cache=True)
def fully_tried(path, K, S):
    """No state of path[0..K] has an untried action left (IAVRL's fixed point, step 9)."""
    for m in range(K + 1):
        if S[m, path[m]].untried > 0:
            return False
    return True


@njit(cache=True)
def converged(run, loop, S):
    """Step 9: "until the return is no longer updated". CONV_FIXED_POINT (iavrl, iavrl-plus): no
    state of the (successful) exploitation has an untried action left, so a learner that explores
    only untried actions explores nowhere on it and every later episode repeats it; else the
    return unchanged (or no better) over `patience` exploitations (`window_passed`)."""
    if loop.convergence == CONV_FIXED_POINT:
        r = run.rec[0]
        return r.last >= 0 and fully_tried(run.path, r.K, S)
    return window_passed(run, loop)
