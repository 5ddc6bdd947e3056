"""iavrl-plus: IAVRL (section 5.2) with a monotone backup and bootstrapped continuations, an
improvement of this project, NOT the paper's algorithm (the faithful one is `iavrl`;
docs/iavrl-plus.md compares the two with measured numbers).

Same grid MDP, prior knowledge, terminal set, reward and penalty (23), exploitation (step 8),
"explore only while untried actions remain" and step-9 tests (`_loop.converged`) as `iavrl` (`_mdp`,
`_actions`, `_qstore`); it shares no code with iavrl.py. What differs:

- Monotone backup instead of the overwrite of (25): the MDP is deterministic, so the best outcome
  seen after an action is a lower bound of its optimal value and Q(S_k, A_k) <- max(Q, new).
  After a successful episode `new` is the return-to-go, the rewards (23) from step k to the end of
  the profile (the terminal set included), so the greedy policy follows the best continuation
  found. After a violation at step K the violating action gets the penalty R_{K+1} (its next state
  violates) and each earlier step the value of (25), R_{k+1} + rho^(K-k) R_{K+1}, which no longer
  lowers a success it already had.
- Local exploration: an exploring step (probability epsilon = 0.01, only where untried actions
  remain) takes the lowest untried level above the state's best action, a local trial of the
  best continuation found (`explore_pick`; with no tried action, or none above the best
  untried, the highest untried level); with the paper's epsilon = 0.4 an episode deviates at
  ~200 of its 527 steps and rarely succeeds, which stalled the improvement at ~99.4 %.
- Bootstrapped continuations: V(S) is the best return-to-go observed from state S. In a state
  from which no success has been seen yet (V = 0, typically just after an exploring step), the
  greedy step takes the action maximising R + V(S') (the target of (15) with gamma = 1) over the
  next states S' with V(S') > 0, so a deviation can rejoin the best trajectory found; if no next
  state has one, the usual greedy step (untried ties broken by `ties`).
- Step 9: by default "no-better", no exploitation has beaten the best return for `patience`
  exploitations in a row (the fixed point of iavrl needs every action of every state on the path
  tried, far beyond 500,000 episodes on 527 x 2000)."""

from collections import namedtuple
from dataclasses import dataclass

import numpy as np
from numba import njit

from ._kernels import kernels
from ._learn import GridLearner, LearnerSettings
from ._nrt import njit_without_refcounts
from ._qstore import ONGOING, SUCCESS, TIES, TIES_HIGHEST, greedy, is_tried, pick_untried, set_q, transition
from ._rng import rng_uniform
from .base import register

EXPLORE_PICKS = (*TIES, "above-best")   # the `explore_pick` settings; TIES_* and then:
ABOVE_BEST = 3

Hyper = namedtuple("Hyper", "rho mu p_explore explore_ties ties exploit_ties V tail")
# V[k, i]: the best return-to-go observed from state (k, i) (0 = no success seen from it);
# tail[k]: the rewards (23) along the terminal set from point k on.


@njit(cache=True, inline="always")
def _raise_q(k, i, a, v, S, Q):
    """Q(S, A) <- max(Q(S, A), v); an untried action takes v."""
    q = Q[S[k, i].off + a]
    if not is_tried(q) or v > q:
        set_q(k, i, a, v, S, Q)


@njit(cache=True)
def _bootstrapped(k, i, S, V, delta):
    """The action of (k, i) with the best estimate R + V(S') (the target of (15) with gamma = 1)
    among those whose next state S' has a success seen from it (V(S') > 0, V the best
    return-to-go observed from a state); -1 if there is none."""
    lo = S[k, i].lo
    best, bv = -1, 0.0
    for x in range(S[k, i].w - 1, -1, -1):
        q = V[k + 1, lo + x]
        if q > 0.0:
            v = (i + lo + x) * delta + q
            if v > bv:
                best, bv = x, v
    return best


@njit(cache=True)
def _untried_above_best(k, i, S, Q):
    """The lowest untried level above the state's best tried action (a local improvement of the
    best continuation found); -1 if no action is tried or none above the best is untried."""
    b = S[k, i].best
    if b < 0:
        return -1
    o = S[k, i].off
    for x in range(b + 1, S[k, i].w):
        if not is_tried(Q[o + x]):
            return x
    return -1


@njit(cache=True, inline="always")
def choose(k, i, S, Q, hp, delta, p_explore, ties, rng, last_point):
    """An exploring step (probability p_explore, only where untried actions remain) takes an
    untried action by `explore_ties`; otherwise, from a state without an observed success, the
    bootstrapped action, else the greedy one (`ties`)."""
    if S[k, i].untried > 0 and p_explore > 0.0 and rng_uniform(rng) < p_explore:
        if hp.explore_ties == ABOVE_BEST:
            a = _untried_above_best(k, i, S, Q)
            return a if a >= 0 else pick_untried(k, i, S, Q, TIES_HIGHEST, rng)
        return pick_untried(k, i, S, Q, hp.explore_ties, rng)
    a = _bootstrapped(k, i, S, hp.V, delta) if hp.V[k, i] == 0.0 and not last_point else -1
    return a if a >= 0 else greedy(k, i, S, Q, ties, rng)


@njit_without_refcounts(cache=True)     # the step loop: no reference counting (_nrt.py)
def episode(g, hp, run, S, Q, explore, learn):
    """One episode from (0, 0) (steps 4-7), then, if `learn`, the monotone backup of Q and V: after
    a success every step gets max(Q, its return-to-go); after a violation at K, Q(S_K, A_K) <- the
    penalty R_{K+1} and each earlier step max(Q, R_{k+1} + rho^(K-k) R_{K+1}). Returns (outcome, K)."""
    p = hp.p_explore if explore else 0.0
    ties = hp.ties if explore else hp.exploit_ties
    path, delta = run.path, g.delta
    k, i, j, a = 0, 0, 0, 0
    while True:
        path[k] = i
        a = choose(k, i, S, Q, hp, delta, p, ties, run.rng, k + 2 >= g.s.size)
        j, outcome = transition(k, i, a, g, S, Q, run.fill, True)
        if outcome != ONGOING:
            break
        k, i = k + 1, j
    if learn:
        V = hp.V
        if outcome == SUCCESS:
            togo = (i + j) * delta + hp.tail[k + 1]
            _raise_q(k, i, a, togo, S, Q)
            V[k, i] = max(V[k, i], togo)
            for m in range(k - 1, -1, -1):
                togo += (path[m] + path[m + 1]) * delta
                _raise_q(m, path[m], path[m + 1] - S[m, path[m]].lo, togo, S, Q)
                V[m, path[m]] = max(V[m, path[m]], togo)
        else:
            R = -hp.mu * (i + j) * delta
            set_q(k, i, a, R, S, Q)
            discounted = R
            for m in range(k - 1, -1, -1):
                discounted *= hp.rho
                im, jm = path[m], path[m + 1]
                _raise_q(m, im, jm - S[m, im].lo, (im + jm) * delta + discounted, S, Q)
    return outcome, k


learn_kernel, exploit_kernel = kernels("iavrl_plus", episode)   # steps 4-9 around `episode` (_kernels.kernels)


@dataclass
class IAVRLPlusSettings(LearnerSettings):
    """iavrl's settings (section 6.1 values); `exploit_after` and `exploit_learns` are not used:
    exploitation follows each successful exploration and does not learn."""
    rho: float = 0.8                 # discount factor of (25) for the steps before a violation (section 6.1)
    prior_reward: float = 1.0        # prior Q = +(sd_k + sd_{k+1}) within constraints (section 6.1)
    prior_penalty: float = 1.25      # prior Q = -1.25 (sd_k + sd_{k+1}) out of constraints (section 6.1)
    ties: str = "random"             # greedy ties among untried actions in the learning episodes: "random" (the
                                     # exploitation takes the lowest), "lowest", "highest"
    epsilon: float = 0.01            # P(an exploring step): ours, not the paper's 0.4 (a few deviations an episode,
                                     # each a local trial of the best continuation; measured in docs/iavrl-plus.md)
    explore_pick: str = "above-best"  # the untried action an exploring step takes: "above-best" (the lowest untried
                                      # level above the state's best action), "highest", "random", "lowest"
    convergence: str = "no-better"   # step 9: "no-better" (no new best return), "unchanged" (same return),
                                     # "fixed-point" (no untried action on the path)
    patience: int = 200              # with "no-better" / "unchanged": exploitations in a row the test needs (0 =
                                     # never converge)


@register
class IAVRLPlus(GridLearner):
    name = "iavrl-plus"
    summary = "iavrl with a monotone (max) backup of the return-to-go and optimistic exploration (not the paper's)"
    Settings = IAVRLPlusSettings
    convergence_tests = ("no-better", "unchanged", "fixed-point")
    setting_choices = {"explore_pick": EXPLORE_PICKS}
    learn_kernel = staticmethod(learn_kernel)
    exploit_kernel = staticmethod(exploit_kernel)

    def loop(self, st):
        return super().loop(st)._replace(exploit_every=False, exploit_learns=False)

    def hyper(self, st, g):
        tail = np.zeros(g.s.size + 1)
        for k in range(g.s.size - 2, g.kT - 1, -1):
            tail[k] = tail[k + 1] + (g.T[k] + g.T[k + 1]) * g.delta
        return Hyper(float(st.rho), float(st.mu), self.p_explore(st), EXPLORE_PICKS.index(st.explore_pick), *self.ties(st),
                     np.zeros((g.s.size, g.M + 1)), tail)
