"""iql: the improved Q-learning of section 5.1, steps 1-9, on the grid MDP of `_grid`.

Step 3 prior knowledge (+-25 (sd_k + sd_{k+1}), section 6.1) and terminal set; step 5
epsilon-greedy over the action range of section 4.2 with negative actions neglected (`choose`);
step 6 end on reaching or crossing the terminal set; step 7 a next state violates when its limits
do or every action it has is negative; update (15) with alpha = gamma = 0.8 and the reward /
penalty (23), mu = 1.25 (`episode`); step 8 exploitation with epsilon = 0 after each successful
exploration; step 9 until the exploitation return is no longer updated (`converged`) or 500,000
episodes (the loop: `_learn`). The readings of the text: docs/rl-readings.md."""

from collections import namedtuple
from dataclasses import dataclass

from numba import njit

from ._grid import (SUCCESS, VIOLATION, greedy, hits_terminal, max_q, pick_nonnegative, rng_uniform, set_q, violates,
                    visit)
from ._learn import (GridLearner, LearnerSettings, exploited, explored, finished, next_episode, stop_converged,
                     window_passed)
from ._nrt import njit_without_refcounts
from .base import register

Hyper = namedtuple("Hyper", "alpha gamma mu p_explore ties exploit_ties")


@njit(cache=True, inline="always")
def choose(k, i, S, Q, p_explore, ties, rng):
    """Step 5: with probability p_explore a random action with Q >= 0 (negative ones neglected),
    else the greedy one."""
    if p_explore > 0.0 and rng_uniform(rng) < p_explore:
        a = pick_nonnegative(k, i, S, Q, rng)
        if a >= 0:
            return a
    return greedy(k, i, S, Q, ties, rng)


@njit_without_refcounts(cache=True)     # the step loop: no reference counting (_nrt.py)
def episode(g, hp, run, S, Q, explore, learn):
    """Steps 4-7 from (0, 0), each step updated by (15): Q(S_k, A_k) += alpha (R_{k+1} + gamma
    max_A Q(S_{k+1}, A) - Q(S_k, A_k)), R of (23); at a terminal or violating next state there is
    no future (max Q = 0). Returns (outcome, K)."""
    p = hp.p_explore if explore else 0.0
    ties = hp.ties if explore else hp.exploit_ties
    k, i = 0, 0
    while True:
        run.path[k] = i
        a = choose(k, i, S, Q, p, ties, run.rng)
        jlo = S[k, i].lo
        j = jlo + a
        if hits_terminal(k, i, j, jlo, jlo + S[k, i].w - 1, g.T, g.kT):
            outcome = SUCCESS
            break
        if S[k + 1, j].off < 0:                # first visit: allocate its block
            visit(k + 1, j, g, S, Q, run.fill)
        if violates(k + 1, j, S, True):
            outcome = VIOLATION
            break
        if learn:
            q = Q[S[k, i].off + a]
            set_q(k, i, a, q + hp.alpha * ((i + j) * g.delta + hp.gamma * max_q(k + 1, j, S) - q), S, Q)
        k, i = k + 1, j
    if learn:
        R = (i + j) * g.delta if outcome == SUCCESS else -hp.mu * (i + j) * g.delta
        q = Q[S[k, i].off + a]
        set_q(k, i, a, q + hp.alpha * (R - q), S, Q)
    return outcome, k


@njit(cache=True)
def converged(run, loop):
    """Step 9: "the return is no longer updated" over `patience` exploitations (`window_passed`)."""
    return window_passed(run, loop)


@njit(cache=True)
def learn_kernel(g, hp, loop, run, S, Q, n):
    """Steps 4-9 for up to n more exploration episodes (the loop of `_learn`)."""
    for _ in range(n):
        if not next_episode(run, loop, g, Q):
            return
        outcome, K = episode(g, hp, run, S, Q, True, True)
        if explored(run, loop, outcome, K):
            outcome, K = episode(g, hp, run, S, Q, False, loop.exploit_learns)
            exploited(run, g, outcome, K)
            if converged(run, loop):
                stop_converged(run)
                return


@njit(cache=True)
def exploit_kernel(g, hp, run, S, Q):
    """The final policy: one exploitation (epsilon = 0) without learning."""
    outcome, K = episode(g, hp, run, S, Q, False, False)
    finished(run, g, outcome, K)


@dataclass
class IQLSettings(LearnerSettings):
    alpha: float = 0.8               # learning coefficient of (15) (section 6.1)
    gamma: float = 0.8               # discount factor of (15) (section 6.1)


@register
class IQL(GridLearner):
    name = "iql"
    summary = "paper section 5.1: improved Q-learning with prior knowledge on the N x M grid"
    Settings = IQLSettings
    learn_kernel = staticmethod(learn_kernel)
    exploit_kernel = staticmethod(exploit_kernel)

    def hyper(self, st, g):
        return Hyper(float(st.alpha), float(st.gamma), float(st.mu), self.p_explore(st), *self.ties(st))
