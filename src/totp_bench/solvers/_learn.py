"""The solver face of the grid learners (q-learning, iql, iavrl, iavrl-plus): the settings they
share (the paper's values, section 6.1) and `GridLearner`, which builds the grid MDP (`_mdp`), runs
the learner's kernels of steps 4-9 (`_kernels`, `_loop`) and reports the run.

The kernel runs in chunks of episodes (`GridLearner.learn`), so that a run can report its
progress and the Q pool can grow between chunks; a run's result does not depend on the chunk
sizes. When the loop ends, one more exploitation of the final Q is the run's result ("the policy
it ends with"): if it violates, the run has failed ("final exploitation infeasible"), and the best
feasible exploitation seen is reported beside it, flagged, with its episode."""

import dataclasses
import time
from dataclasses import dataclass

import numpy as np

from ._actions import pair_ok
from ._loop import (CONVERGED, CONVERGENCE, MAX_EPISODES, POOL_FULL, RUNNING, START_TERMINAL, START_VIOLATES, Loop,
                    begin, new_run)
from ._mdp import LEARNER_CAPABILITIES, PRIOR_ACTIONS, PRIOR_LIMITS, TERMINAL_TESTS, PriorReading, posed_mdp
from ._qstore import (BYTES_PER_ENTRY, BYTES_PER_STATE, INITIAL_POOL, SUCCESS, TIES, TIES_LOWEST, TIES_RANDOM, grown,
                      headroom, store_new, visited_states)
from .base import Settings, Solution, Solver, failed


@dataclass
class LearnerSettings(Settings):
    """Settings every grid learner has; the paper's values (section 6.1) as defaults. The readings
    of the text and their measured effects: docs/rl-readings.md."""
    levels: int = 2000               # M, sd levels (section 4.12; the paper's grids 500, 1000, 1500, 2000)
    prior: bool = True               # step 3: prior knowledge (NIGM under constant torque) and its terminal set;
                                     # false = NIGM's braking curve
    terminal_test: str = "actions"   # step 3 "the last part that does not violate constraints": "actions" = every
                                     # step of it is an action (a snapped success stays feasible), "states" = every
                                     # state has a non-empty u-interval (the text read literally)
    prior_actions: str = "trajectory"  # step 3 / 6.1: which actions get a prior Q value: "trajectory" = every action
                                     # step of the NIGM trajectory before the terminal set (+ or -), "positive" = its +
                                     # ones only, "none" = the terminal set alone
    prior_limits: str = "constant"   # step 3: NIGM plans the prior under "constant" torque limits (the text) or the
                                     # problem's own ("active")
    prior_levels: int = 0            # step 3: the grid NIGM plans the prior on: 0 = the learner's M levels, else its own
                                     # (its profile floored onto the learner's levels)
    max_episodes: int = 500_000      # section 6.1
    epsilon: float = 0.4             # "greed factor" of epsilon-greedy (section 6.1)
    epsilon_means: str = "explore"   # reading of 0.4: "explore" = P(random action), "greedy" = P(greedy action)
    ties: str = "highest"            # argmax ties among untried (Q = 0) actions: "highest" (the fastest), "lowest",
                                     # "random" (the exploration episodes draw; the exploitation takes the lowest)
    mu: float = 1.25                 # penalty factor of (23) (section 6.1)
    prior_reward: float = 25.0       # prior Q = +25 (sd_k + sd_{k+1}) within constraints (section 6.1)
    prior_penalty: float = 25.0      # prior Q = -25 (sd_k + sd_{k+1}) out of constraints (section 6.1)
    exploit_after: str = "success"   # step 8: exploitation after each "success"ful exploration (step 6), or after
                                     # "every" episode
    exploit_learns: bool = False     # whether the epsilon = 0 exploitation of step 8 also updates Q
    convergence: str = "unchanged"   # step 9 "return no longer updated": "unchanged" (the same return) or "no-better"
                                     # (no new best)
    patience: int = 1000             # step 9: ... for this many exploitations in a row (0 = never converge)


CHOICES = {"epsilon_means": ("explore", "greedy"), "ties": TIES, "terminal_test": TERMINAL_TESTS,
           "prior_actions": PRIOR_ACTIONS, "prior_limits": PRIOR_LIMITS,
           "exploit_after": ("success", "every"), "explore_among": ("untried", "non-negative"),
           "violation_step": ("penalty", "double"), "success_update": ("reward", "final-reward")}

CHUNK_SECONDS = 0.25   # a chunk of episodes runs about this long between two progress reports


class GridLearner(Solver):
    """A registered learner sets name, summary, Settings, its numba kernels `learn_kernel(g, hp,
    loop, run, S, Q, n)` (up to n more exploration episodes) and `exploit_kernel(g, hp, run, S, Q)`
    (one exploitation, no learning), both made from its episode by `_kernels.kernels`, `hyper(st,
    g)` (its episode's named tuple of settings) and `convergence_tests`. `progress`, if set, is
    called after each chunk with a dict (episodes, max_episodes, seconds, first_success,
    best_return)."""
    convergence_tests = ("unchanged", "no-better")
    capabilities = LEARNER_CAPABILITIES
    negative_counts = True             # step 7: "every action negative" violates (not in q-learning)
    progress = None

    @classmethod
    def choices(cls) -> dict:
        names = {f.name for f in dataclasses.fields(cls.Settings)}
        return {**{k: v for k, v in CHOICES.items() if k in names}, "convergence": cls.convergence_tests,
                **cls.setting_choices}

    @staticmethod
    def p_explore(st) -> float:
        return st.epsilon if st.epsilon_means == "explore" else 1.0 - st.epsilon

    @staticmethod
    def ties(st) -> tuple:
        """(ties of the exploration episodes' greedy steps, ties of the exploitation): the
        exploitation draws no random number, so "random" exploits with the lowest level."""
        t = TIES.index(st.ties)
        return t, TIES_LOWEST if t == TIES_RANDOM else t

    def _solve(self, problem) -> Solution:
        st = self.settings
        reading = PriorReading(st.terminal_test, st.prior_actions, st.prior_limits, int(st.prior_levels))
        mdp, t0 = posed_mdp(self, problem, "prior" if st.prior else "braking", reading)
        if t0 is None:
            return mdp
        t1 = time.perf_counter()
        run, Q, S = self.learn(st, mdp)
        t2 = time.perf_counter()
        return self._solution(problem, mdp, run, Q, S, t1 - t0, t2 - t1)

    def loop(self, st) -> Loop:
        return Loop(st.exploit_after == "every", bool(st.exploit_learns), CONVERGENCE[st.convergence],
                    int(st.patience), int(st.max_episodes), self.negative_counts)

    def learn(self, st, mdp):
        """Steps 4-9 in chunks of the compiled kernel, then the final exploitation. Returns the run,
        the Q pool and the state records."""
        g, loop = mdp.grid, self.loop(st)
        hp = self.hyper(st, g)
        N, M = g.s.size, g.M
        run = new_run(N, loop.max_episodes, st.seed)
        S, Q = store_new(N, M, max(INITIAL_POOL, 2 * headroom(N, M)))
        begin(run, loop, g, S, Q, mdp.prior, float(st.prior_reward), float(st.prior_penalty))
        rec, chunk, t0 = run.rec[0], 64, time.perf_counter()
        while rec["stop"] in (RUNNING, POOL_FULL):
            rec["stop"] = RUNNING
            Q = grown(Q, int(run.fill[0]), 2 * headroom(N, M))
            ta = time.perf_counter()
            e0 = int(rec["episode"])
            self.learn_kernel(g, hp, loop, run, S, Q, chunk)
            dt, de = time.perf_counter() - ta, int(rec["episode"]) - e0
            if de:                              # aim at CHUNK_SECONDS a chunk (episodes slow down as they succeed)
                chunk = int(min(4 * chunk, max(16, de * CHUNK_SECONDS / max(dt, 1e-4))))
            if self.progress is not None:
                self.progress(self._progress(rec, loop, mdp, time.perf_counter() - t0))
        if rec["stop"] in (CONVERGED, MAX_EPISODES):
            Q = grown(Q, int(run.fill[0]), 2 * headroom(N, M))
            self.exploit_kernel(g, hp, run, S, Q)    # the final policy (run.rec.outcome, .K, run.levels)
        return run, Q, S

    @staticmethod
    def _progress(rec, loop, mdp, seconds) -> dict:
        return {"episodes": int(rec["episode"]), "max_episodes": loop.max_episodes, "seconds": seconds,
                "first_success": int(rec["first"]) if rec["first"] > 0 else None,
                "best_return": float(rec["best"] * mdp.delta) if rec["best"] >= 0 else None}

    def _solution(self, problem, mdp, run, Q, S, build_time, solve_time):
        rec = run.rec[0]
        M, N, n = mdp.M, problem.N, int(rec["n_curve"])
        stop = int(rec["stop"])
        cret = run.curve_ret[:n]
        final_ok = stop == START_TERMINAL or (stop in (CONVERGED, MAX_EPISODES) and rec["outcome"] == SUCCESS)
        converged = stop in (CONVERGED, START_TERMINAL)
        best = int(rec["best"])
        extras = {**mdp.info,
                  "first_success_episode": int(rec["first"]) if rec["first"] > 0 else None,
                  "converged": converged, "convergence_episode": int(rec["run_start"]) if converged else None,
                  "episodes": int(rec["episode"]), "steps": int(rec["steps"]),
                  "learning_curve": (run.curve_ep[:n].copy(), np.where(cret >= 0, cret * mdp.delta, np.nan)),
                  "final_exploitation_feasible": bool(final_ok),
                  "best_exploitation_return": best * mdp.delta if best >= 0 else None,
                  "best_exploitation_episode": int(rec["best_episode"]) if best >= 0 else None,
                  "q_entries": int(run.fill[0]), "states_visited": int(visited_states(S)),
                  "q_bytes": int(Q.size) * BYTES_PER_ENTRY, "summary_bytes": N * (M + 1) * BYTES_PER_STATE}
        if best >= 0:
            extras["best_level_path"] = run.best_levels.copy()
        times = {"build_time": build_time, "solve_time": solve_time, "extras": extras}
        if stop == START_VIOLATES:
            return failed(self.name, problem, "failed", "the start state (0, 0) violates (step 7)", **times)
        if not final_ok:
            where = int(rec["K"]) + 1
            seen = (f"the best feasible exploitation: G = {best * mdp.delta:.4f} at episode {int(rec['best_episode'])}"
                    if best >= 0 else "no exploitation was feasible")
            return failed(self.name, problem, "failed", f"final exploitation infeasible: it violates at s = "
                          f"{problem.s[min(where, N - 1)]:.6f} (point {where}) after {int(rec['episode'])} episodes; "
                          f"{seen}", **times)
        levels = run.levels.copy()
        extras["level_path"] = levels
        status, reason = "feasible", ""
        ok, _ = pair_ok(levels, mdp.s, mdp.delta, M, mdp.args)
        if not ok.all():      # possible only with terminal_test = "states": its terminal set holds such steps
            k = int(np.argmin(ok))
            status, reason = "failed", (f"{int(np.sum(~ok))} steps of the profile are not actions of the grid MDP, the "
                                        f"first at s = {problem.s[k]:.6f} (point {k}): it violates the limits there")
        return Solution(self.name, problem.s.copy(), levels * mdp.delta, status, reason=reason,
                        build_time=build_time, solve_time=solve_time, exact=True, extras=extras)
