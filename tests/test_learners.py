"""The grid learners q-learning, iql and iavrl (paper sections 3, 5.1, 5.2) on small grids: their
trajectories pass the grid feasibility test and never beat grid-dp, iavrl converges to a pinned
share of the grid optimum, runs are reproducible across processes, the terminal sets are
followable, the per-state summaries of the Q store stay exact, and the Q store of a 527 x 2000 run
is bounded well below 2 GB."""

import dataclasses
import re
import subprocess
import sys

import numpy as np
import pytest
from numba import njit

from totp_bench.errors import SettingsError
from totp_bench.solvers import make_solver, solver_class
from totp_bench.solvers._actions import action_range
from totp_bench.solvers._mdp import PriorReading, build_mdp, hits_terminal
from totp_bench.solvers._qstore import BYTES_PER_ENTRY, BYTES_PER_STATE, grown, is_tried, set_q, store_new, visit
from conftest import IAVRL_PCT_SEED0, grid_violations

M = 100
LEARNERS = ("q-learning", "iql", "iavrl")
BUDGET = {"q-learning": 3000, "iql": 3000, "iavrl": 500_000}
PCT_TOL = 0.05
SMALL = {"ties": "random"}
# On these 60 uniform points the default ties = "highest" makes the first greedy walks fast and
# short, so (25)'s discounted penalty falls on the first actions until the start state dies: iavrl
# never succeeds (measured, seed 0; test_highest_ties_kill_the_start_of_a_short_path). The small
# cases run with random ties; the reference problem (527 selective points) with the defaults.


def learn(problem, name, **settings):
    return make_solver(name, {"levels": M, "max_episodes": BUDGET[name], **SMALL, **settings}).solve(problem)


@pytest.fixture(scope="module")
def grid_optimum(small_problem):
    return make_solver("grid-dp", {"levels": M}).solve(small_problem).sd.sum()


@pytest.fixture(scope="module")
def runs(small_problem):
    return {(name, prior): learn(small_problem, name, prior=prior) for name in LEARNERS for prior in (True, False)}


def test_iavrl_converges_to_its_pinned_share_of_the_grid_optimum(runs, grid_optimum):
    sol = runs["iavrl", False]
    ex = sol.extras
    assert sol.status == "feasible" and ex["converged"] and ex["final_exploitation_feasible"]
    assert ex["first_success_episode"] <= ex["convergence_episode"] <= ex["episodes"] < BUDGET["iavrl"]
    pct = 100 * sol.sd.sum() / grid_optimum
    assert pct == pytest.approx(IAVRL_PCT_SEED0, abs=PCT_TOL)


def test_a_final_exploitation_that_violates_fails_the_run_and_carries_the_best_feasible_one(small_problem,
                                                                                            grid_optimum):
    """The result is the policy the run ends with: iavrl with the prior and the fixed-point test
    here never converges and ends with a greedy policy that violates (measured, seed 0), so the run
    fails, and the best feasible exploitation is reported beside it (episode, return, levels),
    never as the run's profile."""
    sol = learn(small_problem, "iavrl", prior=True, convergence="fixed-point")
    ex = sol.extras
    assert sol.status == "failed" and sol.reason.startswith("final exploitation infeasible: it violates at s = ")
    assert np.all(np.isnan(sol.sd)) and not ex["final_exploitation_feasible"]
    assert f"the best feasible exploitation: G = {ex['best_exploitation_return']:.4f} at episode " \
        f"{ex['best_exploitation_episode']}" in sol.reason
    best = ex["best_level_path"] * ex["delta"]
    assert best.sum() == pytest.approx(ex["best_exploitation_return"], rel=1e-12) and best.sum() <= grid_optimum + 1e-9
    assert grid_violations(small_problem, best, M) == []
    episodes, returns = ex["learning_curve"]
    assert np.nanmax(returns) == pytest.approx(ex["best_exploitation_return"], rel=1e-12)
    assert np.isnan(returns[-1]) and episodes[-1] == ex["episodes"]      # the final exploitation, recorded


def test_highest_ties_kill_the_start_of_a_short_path(small_problem):
    """The default ties on 60 uniform points: every episode is short, the penalty of (25) reaches
    the first actions and the start state's actions all turn negative (measured, seed 0)."""
    sol = make_solver("iavrl", {"levels": M, "prior": False, "max_episodes": 20_000}).solve(small_problem)
    assert sol.status == "failed" and sol.extras["first_success_episode"] is None
    assert sol.reason.startswith("final exploitation infeasible") and "no exploitation was feasible" in sol.reason


@pytest.mark.parametrize("name", LEARNERS)
@pytest.mark.parametrize("prior", [True, False])
def test_learner_trajectory_is_grid_feasible_and_not_above_grid_dp(name, prior, runs, small_problem, grid_optimum):
    """Every learner succeeds on this case within its budget (measured, seed 0: first success at
    episode 7 with the prior, 1 without, for all three) and its profile is a grid profile."""
    sol = runs[name, prior]
    ex = sol.extras
    assert sol.status == "feasible", sol.reason
    assert 1 <= ex["first_success_episode"] <= ex["episodes"] <= BUDGET[name]
    assert grid_violations(small_problem, sol.sd, M) == []
    assert sol.sd.sum() <= grid_optimum + 1e-9


@pytest.mark.parametrize("name", LEARNERS)
def test_learner_reports_the_paper_columns(name, runs):
    sol = runs[name, False]
    ex = sol.extras
    episodes, returns = ex["learning_curve"]
    assert len(episodes) == len(returns) > 0 and np.all(np.diff(episodes) >= 0)
    assert returns[-1] == pytest.approx(sol.sd.sum(), rel=1e-12)   # the final exploitation's profile
    assert ex["episodes"] <= BUDGET[name] and ex["levels"] == M
    assert 0 < ex["q_entries"] and ex["q_bytes"] >= ex["q_entries"] * BYTES_PER_ENTRY
    assert sol.build_time > 0 and sol.solve_time > 0


def step_9(episodes, returns, convergence, patience):
    """Step 9 replayed here on a learning curve (one return per exploitation, NaN where it
    violated): (the index of the exploitation at which the test first passes, the convergence
    episode) or None. "unchanged": a feasible return equal to the one before, `patience` times in
    a row (the run began at the first of them); "no-better": `patience` exploitations since the
    best return first appeared, the latest feasible (the convergence episode is the best's)."""
    last, same, start = None, 0, None
    best, best_episode, since = -np.inf, None, 0
    for i, (e, r) in enumerate(zip(episodes, returns)):
        feasible = not np.isnan(r)
        if feasible and r > best:
            best, best_episode, since = r, e, 0
        else:
            since += 1
        if feasible and r == last:
            same += 1
        else:
            same, start = 0, e
        last = r
        if convergence == "unchanged" and same >= patience:
            return i, start
        if convergence == "no-better" and best_episode is not None and since >= patience and feasible:
            return i, best_episode
    return None


@pytest.mark.parametrize("name, prior, settings", [
    *((n, p, {}) for n in LEARNERS for p in (True, False)),
    ("q-learning", False, {"patience": 20}), ("iql", False, {"patience": 20}),        # unchanged: converge
    ("iavrl", False, {"convergence": "unchanged", "patience": 5})])
def test_converged_and_its_episode_follow_step_9_replayed_on_the_learning_curve(name, prior, settings, runs,
                                                                                 small_problem):
    """A run that converged stopped at the first exploitation where step 9 passes, before its
    budget, and names the episode step 9 names; a run that did not spent its budget without step 9
    passing (the final exploitation, after the loop, may complete a window: it does not count).
    The defaults on this case: iavrl converges ("no-better", 50), q-learning and iql do not within
    3000 episodes ("unchanged", 1000); with a patience of 20 they do (measured, seed 0)."""
    sol = learn(small_problem, name, prior=prior, **settings) if settings else runs[name, prior]
    st = make_solver(name, {**SMALL, **settings}).settings
    ex = sol.extras
    episodes, returns = ex["learning_curve"]
    passed = step_9(episodes, returns, st.convergence, st.patience)
    if ex["converged"]:
        assert passed is not None and passed[0] == len(episodes) - 1, (passed, len(episodes))
        assert ex["convergence_episode"] == passed[1] and episodes[-1] == ex["episodes"] < BUDGET[name]
    else:
        assert passed is None or passed[0] == len(episodes) - 1, passed
        assert ex["convergence_episode"] is None and ex["episodes"] == BUDGET[name]
    assert ex["converged"] == (name == "iavrl" or bool(settings))


def test_same_seed_same_result_in_another_process(small_problem, runs):
    code = ("import numpy as np; from totp_bench.problem.scenario import Scenario, build; "
            "from totp_bench.solvers import make_solver; "
            "p = build(Scenario(discretisation='uniform', points=60)); "
            f"s = make_solver('iql', {{'levels': {M}, 'max_episodes': {BUDGET['iql']}, 'ties': 'random'}}).solve(p); "
            "print(repr(s.sd.tolist()), s.extras['first_success_episode'], s.extras['episodes'])")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout.split()
    here = runs["iql", True]
    assert np.array_equal(np.array(eval(" ".join(out[:-2]))), here.sd)
    assert int(out[-2]) == here.extras["first_success_episode"] and int(out[-1]) == here.extras["episodes"]


def test_different_seeds_differ(small_problem, runs):
    other = learn(small_problem, "iavrl", prior=False, seed=1)
    assert other.status == "feasible"
    assert not np.array_equal(other.sd, runs["iavrl", False].sd)


@pytest.mark.parametrize("terminal", ["prior", "braking"])
@pytest.mark.parametrize("levels", [50, 100, 2000])
def test_terminal_set_is_a_followable_suffix_ending_at_rest(small_problem, terminal, levels):
    mdp = build_mdp(small_problem, levels, terminal)
    T, kT = mdp.T, mdp.kT
    assert T[-1] == 0 and np.all(T[:kT] == -1) and np.all(T[kT:-1] >= 1)
    for k in range(kT, small_problem.N - 1):
        lo, hi = action_range(k, T[k], mdp.s, mdp.delta, levels, mdp.args)
        assert lo <= T[k + 1] <= hi


def test_reaching_or_crossing_the_terminal_set_needs_its_next_level_in_range():
    T, kT = np.array([-1, 5, 3, 0]), 1
    assert hits_terminal(0, 0, 5, 1, 9, T, kT)          # reaches T at its first point
    assert not hits_terminal(0, 0, 6, 1, 9, T, kT)      # passes above its first point: no crossing there
    assert hits_terminal(1, 2, 4, 1, 4, T, kT)          # crosses from below, T_2 = 3 in range
    assert hits_terminal(1, 7, 2, 2, 8, T, kT)          # crosses from above
    assert not hits_terminal(1, 2, 5, 4, 6, T, kT)      # crosses, but (1, 2) cannot reach T_2 = 3
    assert not hits_terminal(1, 7, 6, 5, 8, T, kT)      # stays above
    assert hits_terminal(2, 4, 0, 0, 0, T, kT)          # the last step to rest


def test_the_last_step_must_stop(small_problem):
    mdp = build_mdp(small_problem, M, "none")
    N = small_problem.N
    ranges = [action_range(N - 2, i, mdp.s, mdp.delta, M, mdp.args) for i in range(1, M + 1)]
    assert all(r in ((0, 0), (1, 0)) for r in ranges) and (0, 0) in ranges and (1, 0) in ranges


def test_prior_values_sit_on_actions_before_the_terminal_set(small_problem):
    mdp = build_mdp(small_problem, M, "prior")
    assert mdp.prior_k.size > 0 and np.all(mdp.prior_k < mdp.kT) and set(np.unique(mdp.prior_sign)) <= {-1, 1}
    for k, i, j in zip(mdp.prior_k, mdp.prior_i, mdp.prior_j):
        lo, hi = action_range(k, i, mdp.s, mdp.delta, M, mdp.args)
        assert lo <= j <= hi


def test_q_store_summaries_stay_exact_under_random_updates(small_problem):
    mdp = build_mdp(small_problem, M, "none")
    S, Q = store_new(small_problem.N, M, 4)
    fill = np.zeros(1, np.int64)
    Q = grown(Q, 0, M + 1)                                       # room for one state's block
    visit(5, 60, mdp.grid, S, Q, fill)
    r = S[5, 60]
    assert r["w"] > 4 and fill[0] == r["w"] and Q.size >= fill[0]
    rng = np.random.default_rng(0)
    for v in rng.choice([-2.0, -0.5, 0.0, 0.5, 1.5, 3.0], size=200):
        set_q(5, 60, int(rng.integers(r["w"])), float(v), S, Q)
        block = Q[r["off"]:r["off"] + r["w"]]
        tried = np.array([is_tried(q) for q in block])
        assert S[5, 60]["untried"] == np.sum(~tried)
        assert S[5, 60]["bestq"] == block[tried].max() and block[S[5, 60]["best"]] == block[tried].max()


@njit
def _q_entries_bound(s, delta, levels, args):
    """Action values of every state with a non-empty range: no Q store can hold more."""
    total = 0
    for k in range(s.size - 1):
        for i in range(0 if k == 0 else 1, 1 if k == 0 else levels + 1):
            lo, hi = action_range(k, i, s, delta, levels, args)
            total += max(0, hi - lo + 1)
    return total


def test_q_store_of_a_527_x_2000_run_stays_under_2_GB(reference_problem, runs, small_problem):
    small = build_mdp(small_problem, M, "none")
    assert runs["iavrl", False].extras["q_entries"] <= _q_entries_bound(small.s, small.delta, M, small.args)
    levels = 2000
    mdp = build_mdp(reference_problem, levels, "none")
    entries = _q_entries_bound(mdp.s, mdp.delta, levels, mdp.args)
    pool = 1.5 * entries * BYTES_PER_ENTRY                      # the pool grows by half: at most 1.5x full
    summaries = reference_problem.N * (levels + 1) * BYTES_PER_STATE
    assert entries > 1e8                                        # tens of millions: a dense M^2 table would be 2e9
    assert pool + summaries < 2e9, (entries, pool, summaries)


READINGS = [("iavrl", {"convergence": "fixed-point"}), ("iavrl", {"convergence": "no-better"}),
            ("iavrl", {"epsilon_means": "greedy"}), ("iavrl", {"ties": "lowest"}), ("iavrl", {"exploit_after": "every"}),
            ("iavrl", {"exploit_learns": True}), ("iavrl", {"violation_step": "double"}),
            ("iavrl", {"success_update": "final-reward"}), ("iavrl", {"explore_among": "non-negative"}),
            ("iql", {"convergence": "no-better", "patience": 50}), ("iql", {"ties": "highest"}),
            ("q-learning", {"prior": True, "exploit_learns": True}), ("iql", {"prior": True, "terminal_test": "states"})]


@pytest.mark.parametrize("name, reading", READINGS)
def test_every_reading_runs_and_stays_on_the_grid(name, reading, small_problem, grid_optimum):
    """Every reading succeeds here within 3000 episodes (measured, seed 0) and stays on the grid;
    only the no-better tests converge that soon (iavrl's default, iql's with patience 50)."""
    sol = make_solver(name, {"levels": M, "max_episodes": 3000, "prior": False, **SMALL, **reading}).solve(small_problem)
    ex = sol.extras
    assert sol.status == "feasible", sol.reason
    assert 1 <= ex["first_success_episode"] <= ex["episodes"] <= 3000
    assert grid_violations(small_problem, sol.sd, M) == [] and sol.sd.sum() <= grid_optimum + 1e-9
    converges = {**dataclasses.asdict(solver_class(name).Settings()), **reading}["convergence"] == "no-better"
    assert ex["converged"] == converges, ex["convergence_episode"]
    if converges:
        assert ex["first_success_episode"] <= ex["convergence_episode"] <= ex["episodes"] < 3000
    else:
        assert ex["convergence_episode"] is None and ex["episodes"] == 3000


@pytest.mark.parametrize("name, key, value, rule", [
    ("iavrl", "epsilon_means", "sometimes", "use one of "), ("iavrl", "ties", "middle", "use one of "),
    ("iavrl", "epsilon", 1.5, "must lie in [0, 1]"), ("iavrl", "levels", 1, "must lie in [2, "),
    ("iql", "convergence", "fixed-point", "use one of "), ("iavrl", "patience", -1, "must lie in [0, ")])
def test_learner_rejects_bad_settings(small_problem, name, key, value, rule):
    """Refused where settings are made (--set, settings files) and by the solve (settings built in
    Python), both naming the setting, its bad value and the rule it breaks."""
    said = f"setting {key} = {value!r}: {rule}"
    with pytest.raises(SettingsError, match=re.escape(said)):
        make_solver(name, {key: value})
    cls = solver_class(name)
    sol = cls(dataclasses.replace(cls.Settings(), **{key: value})).solve(small_problem)
    assert sol.status == "failed", (sol.status, sol.reason)
    assert sol.reason.startswith(said), sol.reason
    assert np.all(np.isnan(sol.sd))


def test_a_run_does_not_depend_on_its_chunks(small_problem, runs, monkeypatch):
    """The kernel runs in chunks of episodes between progress reports; chunks of 16 episodes give
    the same run as the default ones, and the progress reports count up to the episodes run."""
    import totp_bench.solvers._learn as learn_mod
    monkeypatch.setattr(learn_mod, "CHUNK_SECONDS", 1e-9)      # every chunk the smallest, 16 episodes
    solver = make_solver("iavrl", {"levels": M, "max_episodes": BUDGET["iavrl"], **SMALL, "prior": False})
    seen = []
    solver.progress = seen.append
    sol = solver.solve(small_problem)
    ref = runs["iavrl", False]
    assert np.array_equal(sol.sd, ref.sd) and sol.extras["episodes"] == ref.extras["episodes"]
    for a, b in zip(sol.extras["learning_curve"], ref.extras["learning_curve"]):
        assert np.array_equal(a, b, equal_nan=True)
    assert len(seen) >= ref.extras["episodes"] // 64 and seen[-1]["episodes"] == ref.extras["episodes"]
    assert [p["episodes"] for p in seen] == sorted(p["episodes"] for p in seen)
    assert seen[-1]["first_success"] == ref.extras["first_success_episode"]


def test_greedy_with_a_fixed_tie_rule_draws_no_random_number(small_problem):
    """The exploitation (epsilon = 0) is deterministic: greedy() with the lowest or highest rule
    leaves the random stream untouched and takes that end of the untried actions; "random" draws."""
    from totp_bench.solvers._qstore import TIES_HIGHEST, TIES_LOWEST, TIES_RANDOM, greedy
    from totp_bench.solvers._rng import rng_new
    mdp = build_mdp(small_problem, M, "none")
    S, Q = store_new(small_problem.N, M, 4)
    fill = np.zeros(1, np.int64)
    Q = grown(Q, 0, M + 1)
    visit(5, 60, mdp.grid, S, Q, fill)
    w = S[5, 60]["w"]
    set_q(5, 60, w - 1, -1.0, S, Q)                  # the highest level tried, negative
    rng = rng_new(7)
    before = rng.copy()
    assert greedy(5, 60, S, Q, TIES_HIGHEST, rng) == w - 2 and greedy(5, 60, S, Q, TIES_LOWEST, rng) == 0
    assert np.array_equal(rng, before)
    greedy(5, 60, S, Q, TIES_RANDOM, rng)
    assert not np.array_equal(rng, before)
    set_q(5, 60, 3, 2.0, S, Q)                        # a positive tried action: the argmax, no tie
    assert greedy(5, 60, S, Q, TIES_HIGHEST, rng) == 3


def test_the_states_reading_of_the_terminal_set_starts_earlier_and_counts_its_non_actions(reference_problem):
    """Step 3 read literally (every state of the last part feasible) gives a longer terminal set
    than the default (every step an action) on the reference problem, and counts the steps of it
    that are not actions (measured at M = 2000: starts at point 313 against 505)."""
    actions = build_mdp(reference_problem, 2000, "prior", PriorReading(test="actions"))
    states = build_mdp(reference_problem, 2000, "prior", PriorReading(test="states"))
    assert states.kT < actions.kT and actions.info["terminal_non_actions"] == 0
    assert states.info["terminal_non_actions"] > 0
    assert np.array_equal(states.T[actions.kT:], actions.T[actions.kT:])


def test_the_prior_readings_change_the_prior_as_they_say(reference_problem):
    """The readings of section 5.1 step 3 besides the terminal test (PriorReading): which actions
    carry a prior value, the limits NIGM plans under and its own grid (measured on the reference
    problem at M = 500: the paper's reading puts values on most steps before the terminal set, some
    negative; under the active limits the whole NIGM trajectory is feasible: terminal set from 0)."""
    M = 500
    paper = build_mdp(reference_problem, M, "prior")
    k, i, j, sign = paper.prior
    assert k.size > 0 and (sign < 0).any() and (sign > 0).any()
    positive = build_mdp(reference_problem, M, "prior", PriorReading(actions="positive"))
    assert np.array_equal(positive.prior[0], k[sign > 0]) and (positive.prior[3] > 0).all()
    assert np.array_equal(positive.T, paper.T)
    none = build_mdp(reference_problem, M, "prior", PriorReading(actions="none"))
    assert all(a.size == 0 for a in none.prior) and np.array_equal(none.T, paper.T)
    active = build_mdp(reference_problem, M, "prior", PriorReading(limits="active"))
    assert active.kT == 0 and active.kT < paper.kT
    own = build_mdp(reference_problem, M, "prior", PriorReading(levels=4 * M))
    assert own.kT != paper.kT or not np.array_equal(own.prior[1], i)
    assert (own.T[own.kT:] >= 0).all() and (own.T[own.kT:] <= M).all()
