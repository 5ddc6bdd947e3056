"""q-learning: classical Q-learning (paper section 3, Algorithm 1, eq. 15) on the grid MDP of the
learners (`_mdp`, `_actions`, `_qstore`), the baseline IQL and IAVRL improve on; its update (15),
episode and kernels serve iql too (iql.py, a subclass), with the two changes of section 5.1 as
switches of `Hyper`.

Differences from IQL: no prior knowledge by default (all Q start at zero, Algorithm 1), the
exploration picks any action of the range (IQL's step 5 neglects negative ones: `choose`) and a
state counts as violating only when its limits do (IQL's step 7 adds "every action negative":
`negative_counts`). The terminal set, the reward and penalty (23), the exploitation of step 8 and
the convergence test of step 9 are the same as IQL's, so the learners differ only in what the
paper changes."""

from collections import namedtuple
from dataclasses import dataclass

from numba import njit

from ._kernels import kernels
from ._learn import GridLearner, LearnerSettings
from ._nrt import njit_without_refcounts
from ._qstore import ONGOING, SUCCESS, greedy, max_q, pick_nonnegative, set_q, transition
from ._rng import rng_below, rng_uniform
from .base import register

Hyper = namedtuple("Hyper", "alpha gamma mu p_explore ties exploit_ties neglect_negative negative_counts")
# neglect_negative: step 5 of IQL (an exploring step skips actions with Q < 0); negative_counts:
# step 7 of IQL (a state whose actions are all negative violates). Both false in Algorithm 1.


@njit(cache=True, inline="always")
def choose(k, i, S, Q, hp, p_explore, ties, rng):
    """Epsilon-greedy: with probability p_explore a random action of the range (Algorithm 1) or,
    neglect_negative (IQL step 5), a random one with Q >= 0 (greedy if there is none); else the
    greedy one."""
    if p_explore > 0.0 and rng_uniform(rng) < p_explore:
        if not hp.neglect_negative:
            return rng_below(rng, S[k, i].w)
        a = pick_nonnegative(k, i, S, Q, rng)
        if a >= 0:
            return a
    return greedy(k, i, S, Q, ties, rng)


@njit_without_refcounts(cache=True)     # the step loop: no reference counting (_nrt.py)
def episode(g, hp, run, S, Q, explore, learn):
    """One episode from (0, 0), each step updated by (15): Q(S_k, A_k) += alpha (R_{k+1} + gamma
    max_A Q(S_{k+1}, A) - Q(S_k, A_k)), R of (23); at a terminal or violating next state there is
    no future (max Q = 0). Returns (outcome, K)."""
    p = hp.p_explore if explore else 0.0
    ties = hp.ties if explore else hp.exploit_ties
    k, i = 0, 0
    while True:
        run.path[k] = i
        a = choose(k, i, S, Q, hp, p, ties, run.rng)
        j, outcome = transition(k, i, a, g, S, Q, run.fill, hp.negative_counts)
        if outcome != ONGOING:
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


learn_kernel, exploit_kernel = kernels("q_learning", episode)   # steps 4-9 around `episode` (_kernels.kernels)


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

    neglect_negative = False           # step 5: exploring steps skip negative actions (IQL)

    def hyper(self, st, g):
        return Hyper(float(st.alpha), float(st.gamma), float(st.mu), self.p_explore(st), *self.ties(st),
                     self.neglect_negative, self.negative_counts)
