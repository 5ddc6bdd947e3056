"""q-learning: classical Q-learning (paper section 3, Algorithm 1, eq. 15) on the grid MDP of the
learners (`_grid`), the baseline IQL and IAVRL improve on.

Differences from IQL: no prior knowledge by default (all Q start at zero, Algorithm 1), the
exploration picks any action of the range (negative ones are not neglected: `choose`) and a state
counts as violating only when its limits do (not when all its actions are negative). The terminal
set, the reward and penalty (23), the exploitation of step 8 and the convergence test of step 9 are
the same as IQL's, so the three learners differ only in what the paper changes."""

from collections import namedtuple
from dataclasses import dataclass

from numba import njit

from ._grid import SUCCESS, VIOLATION, greedy, hits_terminal, max_q, rng_below, rng_uniform, set_q, violates, visit
from ._learn import (GridLearner, LearnerSettings, exploited, explored, finished, next_episode, stop_converged,
                     window_passed)
from ._nrt import njit_without_refcounts
from .base import register

Hyper = namedtuple("Hyper", "alpha gamma mu p_explore ties exploit_ties")


@njit(cache=True, inline="always")
def choose(k, i, S, Q, p_explore, ties, rng):
    """Algorithm 1's epsilon-greedy: with probability p_explore any action of the range, else the
    greedy one."""
    if p_explore > 0.0 and rng_uniform(rng) < p_explore:
        return rng_below(rng, S[k, i].w)
    return greedy(k, i, S, Q, ties, rng)


@njit_without_refcounts(cache=True)     # the step loop: no reference counting (_nrt.py)
def episode(g, hp, run, S, Q, explore, learn):
    """One episode of Algorithm 1 from (0, 0), each step updated by (15): Q(S_k, A_k) += alpha
    (R_{k+1} + gamma max_A Q(S_{k+1}, A) - Q(S_k, A_k)), R of (23); at a terminal or violating next
    state there is no future (max Q = 0). Returns (outcome, K)."""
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
        if violates(k + 1, j, S, False):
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
    """Step 9 (IQL's): "the return is no longer updated" over `patience` exploitations."""
    return window_passed(run, loop)


@njit(cache=True)
def learn_kernel(g, hp, loop, run, S, Q, n):
    """Up to n more exploration episodes, each success followed by an exploitation (the loop of `_learn`)."""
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
class QLearningSettings(LearnerSettings):
    prior: bool = False              # Algorithm 1 starts from Q = 0; true = the prior knowledge of section 5.1 step 3
    alpha: float = 0.8               # learning coefficient of (15), IQL's value (section 6.1)
    gamma: float = 0.8               # discount factor of (15), IQL's value (section 6.1)


@register
class QLearning(GridLearner):
    name = "q-learning"
    summary = "paper section 3, Algorithm 1: classical Q-learning (15) on the N x M grid"
    Settings = QLearningSettings
    negative_counts = False
    learn_kernel = staticmethod(learn_kernel)
    exploit_kernel = staticmethod(exploit_kernel)

    def hyper(self, st, g):
        return Hyper(float(st.alpha), float(st.gamma), float(st.mu), self.p_explore(st), *self.ties(st))
