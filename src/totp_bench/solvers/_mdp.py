"""The grid MDP of the grid learners (q-learning, iql, iavrl, iavrl-plus) and grid-dp as built
for a problem: the terminal set and the prior knowledge of paper section 5.1 step 3 (values of
section 6.1), the terminal test of step 6, and the named tuple the kernels see (`Grid`). Its
actions are those of section 4.2 (`_actions.action_range`); its Q store, `_qstore`.

Terminal set (step 3): a FOLLOWABLE suffix T_kT..T_{N-1} (T_{N-1} = 0) of a grid trajectory: each
T_{k+1} lies in the action range of (k, T_k). With prior knowledge it is the last feasible part of
the NIGM trajectory (`_nigm.nigm_kernel`) under constant torque limits checked under the active
limits (terminal_test "actions"; "states", the step-3 text read literally, needs only its states
feasible); without, the final braking curve of NIGM under the active limits. A step (k, i) ->
(k+1, j) reaches it when j = T_{k+1}; it crosses it when (k, i) and (k+1, j) lie on opposite sides
of T_k, T_{k+1} (k >= kT). Either ends the episode successfully (step 6), provided T_{k+1} is
itself inside the range of (k, i): the episode's trajectory is then (k, i), (k+1, T_{k+1}), ...,
(N-1, 0), feasible on the grid by construction (methods.md section 8, first pitfall).

The episodes' reward and penalty (23): R = sd_k + sd_{k+1} or -mu (sd_k + sd_{k+1}); the return
(24): G = sum_k sd_k."""

import time
from collections import namedtuple
from dataclasses import dataclass

import numpy as np
from numba import njit

from ._actions import pair_ok
from ._levels import grid_delta
from ._nigm import nigm_kernel   # the prior knowledge of section 5.1 step 3 is NIGM's profile
from .base import Capabilities, failed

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


@njit(cache=True)
def profile(path, K, T, out):
    """Levels of a successful episode into `out`: the agent's up to K, then the terminal set (from
    K + 1, snapped); returns their sum (the return (24) in levels)."""
    total = 0
    for k in range(out.size):               # (loops, not slices: a slice copy needs numba's allocator)
        out[k] = path[k] if k <= K else T[k]
        total += out[k]
    return total


# --- terminal set and prior knowledge (section 5.1 step 3) ----------------------------------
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
