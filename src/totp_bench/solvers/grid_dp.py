"""grid-dp: the exact optimum of the learners' N x M grid MDP by backward dynamic programming
(methods.md section 7), the limit every RL method on that grid can at best reach.

V(k, i) = best value of the rest of the trajectory from state (k, i) over the actions of section
4.2 (eqs. 19-22, `_actions.action_range`), from V(N-1, 0) = 0 backwards: max of the return (24)
G = sum_k sd_k, or min of the execution time T = sum_k 2 Delta_k / (sd_k + sd_{k+1}). One pass,
N * M states, each scanning its range from the top until no lower level can win (`best_step`).
With terminal = "prior" or "braking" it solves the MDP the learners face (reaching or crossing
that terminal set ends a trajectory, which then follows it): the best any learner with that
setting can reach. The default, "none", is the plain grid optimum."""

import time
from dataclasses import dataclass

import numpy as np
from numba import njit

from . import _actions
from ._mdp import LEARNER_CAPABILITIES, posed_mdp
from ._nrt import njit_without_refcounts, without_refcounts
from .base import Settings, Solution, Solver, failed, register


# inlined into `backward_pass` (numba IR, so under its flags, which are action_range's: none): a call
# would copy the 15 array structures of its arguments each time, 40 ns
action_range = without_refcounts(_actions.action_range, inline="always")


@njit(cache=True, inline="always")
def best_step(Vn, P, D, i, a, c):
    """The lowest level j in [a, c] with the largest finite Vn[j] - D[i + j], and that value;
    (-inf, -1) if there is none. Scans down from c and stops at the first j with
    P[j] - D[i + j] < best: P[j] is the maximum of Vn[:j + 1] and D does not increase, so (rounding
    being monotone) no level at or below j can reach the best, let alone beat it. On a rising Vn
    it stops after two levels."""
    bv, bj = -np.inf, -1
    j = c
    while j >= a:                        # (not range(c, a - 1, -1): numba's descending range costs 30 ns)
        if P[j] - D[i + j] < bv:
            break
        v = Vn[j] - D[i + j]
        if v >= bv and v > -np.inf:      # >=: scanning down, a tie goes to the lower level
            bv, bj = v, j
        j -= 1
    return bv, bj


@njit_without_refcounts(cache=True)   # it allocates nothing: no reference counting (_nrt.py)
def backward_pass(s, delta, M, args, T, kT, minimise_time, W, V, nxt, P, D):
    """V and nxt (the best action) of every state, row by row from k = N - 2 (grid_dp_kernel).
    Per row k+1 it finds the lowest and highest level with a finite V (the range is clipped to
    them: -inf never wins), the prefix maxima P of V(k+1, .) and the step costs D by i + j (the
    recursion's own expression, so the same bits; 0 for the return), for `best_step`."""
    N = s.size
    if minimise_time:                            # (D must not increase with i + j: best_step)
        D[0] = np.inf                            # i = j = 0: a step that takes forever
    for k in range(N - 2, -1, -1):
        dk = s[k + 1] - s[k]
        if minimise_time:
            for n in range(1, 2 * M + 1):
                D[n] = 2.0 * dk / (n * delta)
        Vn = V[k + 1]
        lowest, highest, best = M + 1, -1, -np.inf
        for j in range(M + 1):
            if Vn[j] > -np.inf:
                lowest, highest = min(lowest, j), j
            best = max(best, Vn[j])
            P[j] = best
        t1 = T[k + 1] if k + 1 >= kT else -1
        for i in range(0 if k == 0 else 1, 1 if k == 0 else M + 1):   # j >= 1 inside the path
            if k >= kT and i == T[k]:
                V[k, i] = W[k]
                continue
            jlo, jhi = action_range(k, i, s, delta, M, args)
            hit = t1 >= jlo and t1 <= jhi
            if hit and k >= kT:                  # the steps that cross T are no actions
                if i < T[k]:
                    jhi = t1 - 1
                else:
                    jlo = t1 + 1
            # (at k = kT - 1 the scan may include t1, valued V(kT, T_kT) = W(kT): no better than the hit)
            bv, bj = best_step(Vn, P, D, i, max(jlo, lowest), min(jhi, highest))
            if hit and not bv > W[k + 1] - D[i + t1]:
                bv, bj = W[k + 1] - D[i + t1], t1
            if bj >= 0:
                V[k, i] = bv + (0.0 if minimise_time else i * delta)
                nxt[k, i] = bj


@njit(cache=True)
def grid_dp_kernel(s, delta, M, args, T, kT, minimise_time):
    """Exact optimum of the grid MDP with terminal set T (from kT): V(k, i) = best value of the
    rest of the trajectory from (k, i), for max G (24) or min T (minimise_time),

        V(k, i) = i delta + max V(k+1, j)                       (return)
        V(k, i) = max [V(k+1, j) - 2 dk / ((i + j) delta)]      (minus the time)

    over the levels j of the action range of (k, i) (`_actions.action_range`), the lowest j on a tie,
    except that a step onto (k+1, T_{k+1}) is valued W(k+1) (the episode ends and follows T, W its
    value) and preferred on a tie, and steps that cross T are no actions (`_mdp.hits_terminal`);
    states on T have V = W. Returns the level path (empty if (0, 0) cannot reach the end) and its
    value."""
    N = s.size
    V = np.full((N, M + 1), -np.inf)
    nxt = np.full((N, M + 1), -1, np.int32)
    W = np.zeros(N)                              # value of following T from k
    for k in range(N - 2, kT - 1, -1):
        W[k] = W[k + 1] + (-2.0 * (s[k + 1] - s[k]) / ((T[k] + T[k + 1]) * delta) if minimise_time else T[k] * delta)
    backward_pass(s, delta, M, args, T, kT, minimise_time, W, V, nxt, np.empty(M + 1), np.zeros(2 * M + 1))
    L = np.zeros(N, np.int64)
    if V[0, 0] == -np.inf:
        return L[:0], -np.inf
    k = 0
    while k < N - 1 and not (k >= kT and L[k] == T[k]):
        L[k + 1] = nxt[k, L[k]]
        k += 1
    L[k:] = T[k:]
    return L, V[0, 0]


OBJECTIVES = ("return", "time")
TERMINALS = ("none", "prior", "braking")


@dataclass
class GridDPSettings(Settings):
    levels: int = 2000               # M: sd levels i * delta, delta = max_k(velocity-limit sd) / M (section 4.12;
                                     # paper grids 500..2000)
    objective: str = "return"        # "return": max G = sum sd_k (eq. 24), what the learners maximise; "time": min T
                                     # (eq. 13)
    terminal: str = "none"           # "none": the plain grid optimum; "prior" / "braking": the learners' terminal set
                                     # (section 5.1 step 3)


@register
class GridDP(Solver):
    name = "grid-dp"
    summary = "methods.md 7: exact optimum of the N x M grid MDP (backward dynamic programming)"
    capabilities = LEARNER_CAPABILITIES
    Settings = GridDPSettings
    setting_choices = {"objective": OBJECTIVES, "terminal": TERMINALS}

    def _solve(self, problem) -> Solution:
        st = self.settings
        mdp, t0 = posed_mdp(self, problem, st.terminal)
        if t0 is None:
            return mdp
        t1 = time.perf_counter()
        L, value = grid_dp_kernel(mdp.s, mdp.delta, mdp.M, mdp.args, mdp.T, mdp.kT, st.objective == "time")
        t2 = time.perf_counter()
        extras = dict(mdp.info)
        if L.size == 0:
            return failed(self.name, problem, "infeasible", f"no grid trajectory from (0, 0) reaches s = 1 at sd = 0 "
                          f"(grid M = {mdp.M})", build_time=t1 - t0, solve_time=t2 - t1, extras=extras)
        extras.update(level_path=L, value=float(value))
        return Solution(self.name, problem.s.copy(), L * mdp.delta, "optimal", build_time=t1 - t0,
                        solve_time=t2 - t1, exact=True, extras=extras)
