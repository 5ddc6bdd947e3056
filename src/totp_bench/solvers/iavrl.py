"""iavrl: the improved action-value function RL of section 5.2 on the grid MDP of the learners
(`_mdp`, `_actions`, `_qstore`).

The steps of IQL (section 5.1) with two changes. The update is the multi-step action-value
function (25) (`episode`): after an episode that violates at step K, every step k of it gets
Q(S_k, A_k) <- R_{k+1} + rho^(K-k) R_{K+1} (rho = 0.8; R of eq. 23, R_{K+1} the penalty); after a
successful episode every step gets Q(S_k, A_k) <- R_{k+1} (the text defines (25) for violations
only; `success_update`). And a state is explored only while its range has untried actions
(`choose`). Prior Q values +(sd_k + sd_{k+1}) / -1.25 (sd_k + sd_{k+1}) (section 6.1). Step 9
(`_loop.converged`): the exploitation return no better over a short window, or the fixed point.
The readings of the text: docs/rl-readings.md.

The steps of section 5.1 as section 5.2 runs them, and the function (module.function) of each:

  step  what                                      function
  1     N points on the path (4.11)               problem.scenario.discretise (the problem's s)
  2     the N x M grid (4.12)                     _levels.grid_delta, in _mdp.build_mdp
  3     prior knowledge: the NIGM trajectory      _mdp._prior_knowledge (_nigm.nigm_kernel,
        under constant torque, its states         _actions.pair_ok); its prior Q values (6.1)
        checked by (20)-(21); its terminal set    _loop.begin -> _qstore.set_prior
  4     (0, 0) the initial state                  iavrl.episode (k, i = 0, 0); _loop.next_episode
  5     epsilon-greedy over the action range      iavrl.choose (_qstore.pick_untried, _qstore.greedy);
        (4.2), exploring only while untried       the range _actions.action_range, computed at a
        actions remain (5.2)                      state's first visit (_qstore.visit)
  6     reaching or crossing the terminal set     _qstore.transition (_mdp.hits_terminal);
        ends the episode, then step 8             _loop.explored
  7     the next state violates (u-interval       _qstore.transition (_qstore.violates)
        empty, a velocity limit, no action, or
        every action negative): the episode ends
  (25)  the multi-step update of every step of    iavrl.episode, at the episode's end (_qstore.set_q)
        the episode (5.2)
  8     epsilon = 0: the exploitation and its     iavrl.episode(explore=False) in the kernel;
        return (24)                               _loop.exploited (_mdp.profile)
  9     steps 4-8 until the return is no longer   _loop.converged (_loop.window_passed,
        updated or max_episodes                   _loop.fully_tried); the budget: _loop.next_episode
  4-9   the loop                                  iavrl_learn_kernel of _kernels.kernels, in chunks
                                                  (_learn.GridLearner.learn); the final policy
                                                  iavrl_exploit_kernel (_loop.finished)"""

from collections import namedtuple
from dataclasses import dataclass

from numba import njit

from ._kernels import kernels
from ._learn import GridLearner, LearnerSettings
from ._nrt import njit_without_refcounts
from ._qstore import (ONGOING, SUCCESS, TIES_RANDOM, VIOLATION, greedy, pick_nonnegative, pick_untried, set_q,
                      transition)
from ._rng import rng_uniform
from .base import register

Hyper = namedtuple("Hyper", "rho mu p_explore ties exploit_ties explore_untried double_at_K success_bonus")


@njit(cache=True, inline="always")
def choose(k, i, S, Q, hp, p_explore, ties, rng):
    """Section 5.2: explore (probability p_explore) only while the state has untried actions, taking
    a random untried one (or, explore_untried = False, any random action with Q >= 0); else greedy."""
    if p_explore > 0.0 and S[k, i].untried > 0 and rng_uniform(rng) < p_explore:
        a = pick_untried(k, i, S, Q, TIES_RANDOM, rng) if hp.explore_untried else pick_nonnegative(k, i, S, Q, rng)
        if a >= 0:
            return a
    return greedy(k, i, S, Q, ties, rng)


@njit_without_refcounts(cache=True)     # the step loop: no reference counting (_nrt.py)
def episode(g, hp, run, S, Q, explore, learn):
    """Steps 4-7 from (0, 0) without a per-step update; at the end (25) for every step m of the
    episode, K its last: after a violation Q(S_m, A_m) <- R_{m+1} + rho^(K-m) R_{K+1} (at m = K the
    penalty R_{K+1} once, or twice with double_at_K); after a success Q(S_m, A_m) <- R_{m+1} (plus
    rho^(K-m) R_{K+1} with success_bonus). Returns (outcome, K)."""
    p = hp.p_explore if explore else 0.0
    ties = hp.ties if explore else hp.exploit_ties
    k, i = 0, 0
    while True:
        run.path[k] = i
        a = choose(k, i, S, Q, hp, p, ties, run.rng)
        j, outcome = transition(k, i, a, g, S, Q, run.fill, True)
        if outcome != ONGOING:
            break
        k, i = k + 1, j
    if learn:
        R = (i + j) * g.delta if outcome == SUCCESS else -hp.mu * (i + j) * g.delta
        discounted = R                     # rho^(K-m) R_{K+1}, m from K down to 0
        for m in range(k, -1, -1):
            im = run.path[m]
            jm = run.path[m + 1] if m < k else j
            v = (im + jm) * g.delta
            if outcome == VIOLATION:
                v = R * (2.0 if hp.double_at_K else 1.0) if m == k else v + discounted
            elif hp.success_bonus and m < k:
                v += discounted
            discounted *= hp.rho
            set_q(m, im, jm - S[m, im].lo, v, S, Q)
    return outcome, k


learn_kernel, exploit_kernel = kernels("iavrl", episode)   # steps 4-9 around `episode` (_kernels.kernels)


@dataclass
class IAVRLSettings(LearnerSettings):
    rho: float = 0.8                 # discount factor of (25) (section 6.1)
    prior_reward: float = 1.0        # prior Q = +(sd_k + sd_{k+1}) within constraints (section 6.1)
    prior_penalty: float = 1.25      # prior Q = -1.25 (sd_k + sd_{k+1}) out of constraints (section 6.1)
    violation_step: str = "penalty"  # (25) at k = K: "penalty" Q = R_{K+1}; "double" Q = R_{K+1} + rho^0 R_{K+1}
    success_update: str = "reward"   # (25) after a successful episode: "reward" Q = R_{k+1}; "final-reward" adds
                                     # rho^(K-k) R_{K+1}
    explore_among: str = "untried"   # section 5.2: an exploration step picks an "untried" action, or any
                                     # "non-negative" one
    convergence: str = "no-better"   # step 9 "until the return is no longer updated": "no-better" = no exploitation has
                                     # beaten the best return for `patience` in a row (and the latest is feasible),
                                     # "unchanged" = the same return, "fixed-point" = no untried action on the path
    patience: int = 50               # step 9: ... for this many exploitations in a row (0 = never converge)


@register
class IAVRL(GridLearner):
    name = "iavrl"
    summary = "paper section 5.2: multi-step action-value function (25), explores only untried actions"
    Settings = IAVRLSettings
    convergence_tests = ("unchanged", "no-better", "fixed-point")
    learn_kernel = staticmethod(learn_kernel)
    exploit_kernel = staticmethod(exploit_kernel)

    def hyper(self, st, g):
        return Hyper(float(st.rho), float(st.mu), self.p_explore(st), *self.ties(st), st.explore_among == "untried",
                     st.violation_step == "double", st.success_update == "final-reward")
