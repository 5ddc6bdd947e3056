"""iavrl-plus: IAVRL (section 5.2) with a monotone backup and bootstrapped continuations, an
improvement of this project, NOT the paper's algorithm (the faithful one is `iavrl`;
docs/iavrl-plus.md compares the two with measured numbers).

Same grid MDP, prior knowledge, terminal set, reward and penalty (23), exploitation (step 8) and
"explore only while untried actions remain" as `iavrl` (`_grid`). What differs:

- Monotone backup instead of the overwrite of (25): the MDP is deterministic, so the best outcome
  seen after an action is a lower bound of its optimal value and Q(S_k, A_k) <- max(Q, new).
  After a successful episode `new` is the return-to-go, the rewards (23) from step k to the end of
  the profile (the terminal set included), so the greedy policy follows the best continuation
  found. After a violation at step K the violating action gets the penalty R_{K+1} (its next state
  violates) and each earlier step the value of (25), R_{k+1} + rho^(K-k) R_{K+1}, which no longer
  lowers a success it already had.
- Optimistic exploration: an exploring step (probability epsilon, only where untried actions
  remain) takes the highest untried level, the fastest (`explore_pick`).
- Bootstrapped continuations: V(S) is the best return-to-go observed from state S. In a state
  from which no success has been seen yet (V = 0, typically just after an exploring step), the
  greedy step takes the action maximising R + V(S') (the target of (15) with gamma = 1) over the
  next states S' with V(S') > 0, so a deviation can rejoin the best trajectory found; if no next
  state has one, the usual greedy step (untried ties broken by `ties`).
- Step 9: by default "no-better", no exploitation has beaten the best return for `patience`
  exploitations in a row (the fixed point of iavrl needs every action of every state on the path
  tried, far beyond 500,000 episodes on 527 x 2000)."""

from dataclasses import dataclass

import numpy as np
from numba import njit

from ._grid import (_CHOICES, CONVERGENCE, INITIAL_POOL, SUCCESS, VIOLATION, GridLearner, LearnerSettings,
                    _profile, _set_prior, after_exploitation, greedy, hits_terminal, is_converged, is_tried,
                    pick_untried, rng_new, rng_uniform, set_q, store_new, violates, visit, visited_states)
from .base import register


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
def _plus_episode(mdp, T, kT, tail, S, Q, V, used, path, p_explore, explore_ties, ties, learn, rho, mu, rng):
    """One episode from (0, 0) (steps 4-7): an exploring step (probability p_explore, only where
    untried actions remain) takes an untried action by `explore_ties`; otherwise, from a state
    without an observed success, the bootstrapped action, else the greedy one (`ties`). Then, if
    `learn`, the monotone backup of Q and V. tail[k] = the rewards (23) along the terminal set from
    point k on. Returns the pool, its fill, the outcome (SUCCESS / VIOLATION) and K (the last step)."""
    s, delta, M, args = mdp
    k, i, j, a = 0, 0, 0, 0
    while True:
        path[k] = i
        if S[k, i].untried > 0 and p_explore > 0.0 and rng_uniform(rng) < p_explore:
            a = pick_untried(k, i, S, Q, explore_ties, rng)
        else:
            a = _bootstrapped(k, i, S, V, delta) if V[k, i] == 0.0 and k + 2 < s.size else -1
            if a < 0:
                a = greedy(k, i, S, Q, ties, rng)
        jlo = S[k, i].lo
        j = jlo + a
        if hits_terminal(k, i, j, jlo, jlo + S[k, i].w - 1, T, kT):
            outcome = SUCCESS
            break
        if S[k + 1, j].off < 0:
            Q, used = visit(k + 1, j, mdp, S, Q, used)
        if violates(k + 1, j, S, True):
            outcome = VIOLATION
            break
        k, i = k + 1, j
    if learn:
        if outcome == SUCCESS:
            togo = (i + j) * delta + tail[k + 1]
            _raise_q(k, i, a, togo, S, Q)
            V[k, i] = max(V[k, i], togo)
            for m in range(k - 1, -1, -1):
                togo += (path[m] + path[m + 1]) * delta
                _raise_q(m, path[m], path[m + 1] - S[m, path[m]].lo, togo, S, Q)
                V[m, path[m]] = max(V[m, path[m]], togo)
        else:
            R = -mu * (i + j) * delta
            set_q(k, i, a, R, S, Q)
            discounted = R
            for m in range(k - 1, -1, -1):
                discounted *= rho
                im, jm = path[m], path[m + 1]
                _raise_q(m, im, jm - S[m, im].lo, (im + jm) * delta + discounted, S, Q)
    return Q, used, outcome, k


@njit(cache=True)
def plus_learn_kernel(mdp, T, kT, prior, reward_factor, penalty_factor, p_explore, explore_ties, ties, rho, mu,
                      conv_rule, patience, max_episodes, seed, capacity):
    """Steps 4-9 of `_grid.learn_kernel` with `_plus_episode`: after each successful exploration
    an exploitation (epsilon = 0, no learning) whose return is recorded; converged by conv_rule
    (CONV_NO_BETTER, CONV_UNCHANGED or CONV_FIXED_POINT, as in `learn_kernel`; the convergence
    episode is the one whose exploitation gave the final or best return). Returns what
    `learn_kernel` returns."""
    s, delta, M, args = mdp
    N = s.size
    rng = rng_new(seed)
    S, Q = store_new(N, M, capacity)
    Q, used = visit(0, 0, mdp, S, Q, 0)
    Q, used = _set_prior(mdp, S, Q, used, prior, reward_factor, penalty_factor)
    tail = np.zeros(N + 1)
    for k in range(N - 2, kT - 1, -1):
        tail[k] = tail[k + 1] + (T[k] + T[k + 1]) * delta
    V = np.zeros((N, M + 1))
    path = np.zeros(N, np.int64)
    levels = np.zeros(N, np.int64)
    trial = np.zeros(N, np.int64)
    curve_ep = np.zeros(max_episodes, np.int64)
    curve_ret = np.zeros(max_episodes, np.int64)
    n_curve, first, conv, have, same, last, best, run_start = 0, -1, -1, False, 0, -2, -1, 0
    if kT == 0:
        levels[:] = T
        return levels, True, 1, 1, 1, curve_ep[:0], curve_ret[:0], used, Q.size, 1
    if violates(0, 0, S, True):
        return levels, False, -1, -1, 0, curve_ep[:0], curve_ret[:0], used, Q.size, 1
    ep = 0
    while ep < max_episodes:
        ep += 1
        Q, used, outcome, K = _plus_episode(mdp, T, kT, tail, S, Q, V, used, path, p_explore, explore_ties, ties,
                                            True, rho, mu, rng)
        if outcome != SUCCESS:
            continue
        if first < 0:
            first = ep
        if not have:
            _profile(path, K, T, levels)
        Q, used, outcome, K = _plus_episode(mdp, T, kT, tail, S, Q, V, used, path, 0.0, explore_ties, ties,
                                            False, rho, mu, rng)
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


@dataclass
class IAVRLPlusSettings(LearnerSettings):
    """iavrl's settings (section 6.1 values); `exploit_after` and `exploit_learns` are not used:
    exploitation follows each successful exploration and does not learn."""
    rho: float = 0.8                 # discount factor of (25) for the steps before a violation (section 6.1)
    prior_reward: float = 1.0        # prior Q = +(sd_k + sd_{k+1}) within constraints (section 6.1)
    prior_penalty: float = 1.25      # prior Q = -1.25 (sd_k + sd_{k+1}) out of constraints (section 6.1)
    explore_pick: str = "highest"    # the untried action an exploring step takes: "highest" (the fastest), "random",
                                     # "lowest"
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
    setting_choices = {"explore_pick": _CHOICES["ties"]}

    def learn(self, st, mdp, p_explore):
        """GridLearner's solve with `plus_learn_kernel` in place of `learn_kernel`."""
        return plus_learn_kernel((mdp.s, mdp.delta, mdp.M, mdp.args), mdp.T, mdp.kT,
                                 (mdp.prior_k, mdp.prior_i, mdp.prior_j, mdp.prior_sign),
                                 float(st.prior_reward), float(st.prior_penalty), p_explore,
                                 _CHOICES["ties"].index(st.explore_pick), _CHOICES["ties"].index(st.ties), float(st.rho),
                                 float(st.mu), CONVERGENCE[st.convergence], int(st.patience),
                                 int(st.max_episodes), int(st.seed), INITIAL_POOL)
