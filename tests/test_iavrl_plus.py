"""iavrl-plus (the project's improvement of iavrl, docs/iavrl-plus.md) on the small reference
problem (60 uniform points, 100 levels): it converges to a pinned share of the grid optimum,
above the faithful iavrl's, its trajectories pass the independent grid feasibility test and never
beat grid-dp, the same seed gives the same run in another process, and bad settings are refused."""

import dataclasses
import re
import subprocess
import sys

import numpy as np
import pytest

from totp_bench.errors import SettingsError
from totp_bench.solvers import make_solver, solver_class
from conftest import IAVRL_PCT_SEED0, grid_violations

M = 100
BUDGET = 50_000
PLUS_PCT_SEED0 = 99.078       # measured: iavrl-plus, 60 uniform points (junctions, reversals among them) x 100 levels, seed 0, prior
PLUS_PCT_SEED0_NO_PRIOR = 99.574
PCT_TOL = 0.05


def learn(problem, **settings):
    return make_solver("iavrl-plus", {"levels": M, "max_episodes": BUDGET, **settings}).solve(problem)


@pytest.fixture(scope="module")
def grid_optimum(small_problem):
    return make_solver("grid-dp", {"levels": M}).solve(small_problem).sd.sum()


@pytest.fixture(scope="module")
def level_spacing(small_problem):
    """The level spacing delta of section 4.12 recomputed here, not through grid_delta or
    problem.sd_velocity_limit: the largest speed-limited sd, max_k min_j qd_max_j / |q'_j(s_k)|,
    from the robot's joint speed limits and q' of a fresh IK of the path, over M levels."""
    _, qp, _ = small_problem.path.evaluate(small_problem.s)
    with np.errstate(divide="ignore"):
        sd_limit = np.min(small_problem.robot.speed_limits / np.abs(qp), axis=1)
    return float(np.max(sd_limit[np.isfinite(sd_limit)])) / M


@pytest.fixture(scope="module")
def runs(small_problem):
    return {prior: learn(small_problem, prior=prior) for prior in (True, False)}


@pytest.mark.parametrize("prior, pct", [(True, PLUS_PCT_SEED0), (False, PLUS_PCT_SEED0_NO_PRIOR)])
def test_converges_to_its_pinned_share_of_the_grid_optimum(runs, grid_optimum, prior, pct):
    sol = runs[prior]
    ex = sol.extras
    assert sol.status == "feasible" and ex["converged"]
    assert ex["first_success_episode"] <= ex["convergence_episode"] <= ex["episodes"] < BUDGET
    assert 100 * sol.sd.sum() / grid_optimum == pytest.approx(pct, abs=PCT_TOL)


def test_beats_the_faithful_iavrl(runs, grid_optimum):
    assert 100 * runs[True].sd.sum() / grid_optimum > IAVRL_PCT_SEED0 + 5


@pytest.mark.parametrize("prior", [True, False])
@pytest.mark.parametrize("seed", [0, 1, 2])
def test_trajectory_is_grid_feasible_and_not_above_grid_dp(small_problem, grid_optimum, level_spacing, prior,
                                                              seed):
    sol = learn(small_problem, prior=prior, seed=seed)
    assert sol.status == "feasible"
    assert grid_violations(small_problem, sol.sd, M) == []
    assert sol.sd.sum() <= grid_optimum + 1e-9
    levels = sol.extras["level_path"]                # the states the final exploitation visited
    assert levels.dtype.kind == "i" and levels[0] == levels[-1] == 0 and levels.max() <= M
    np.testing.assert_allclose(sol.sd, levels * level_spacing, rtol=1e-8, atol=0)


def test_reports_the_learner_columns(runs):
    ex = runs[True].extras
    episodes, returns = ex["learning_curve"]
    assert len(episodes) == len(returns) > 0 and np.all(np.diff(episodes) >= 0)
    assert returns[-1] == pytest.approx(runs[True].sd.sum(), rel=1e-12)
    assert np.all(np.diff(returns[~np.isnan(returns)]) >= -1e-9)   # the monotone backup: the best never drops
    assert ex["levels"] == M and ex["q_entries"] > 0 and ex["states_visited"] > 0


@pytest.mark.parametrize("convergence", ["unchanged", "fixed-point"])
def test_other_convergence_tests_run_and_stay_on_the_grid(small_problem, grid_optimum, convergence):
    sol = learn(small_problem, convergence=convergence)
    assert sol.status == "feasible"
    assert grid_violations(small_problem, sol.sd, M) == [] and sol.sd.sum() <= grid_optimum + 1e-9


def test_same_seed_same_result_in_another_process(runs):
    code = ("from totp_bench.problem.scenario import Scenario, build; "
            "from totp_bench.solvers import make_solver; "
            "p = build(Scenario(discretisation='uniform', points=60)); "
            f"s = make_solver('iavrl-plus', {{'levels': {M}, 'max_episodes': {BUDGET}}}).solve(p); "
            "print(repr(s.sd.tolist()), s.extras['first_success_episode'], s.extras['episodes'])")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout.split()
    here = runs[True]
    assert np.array_equal(np.array(eval(" ".join(out[:-2]))), here.sd)
    assert int(out[-2]) == here.extras["first_success_episode"] and int(out[-1]) == here.extras["episodes"]


def test_different_seeds_differ(small_problem, runs):
    assert not np.array_equal(learn(small_problem, seed=1).sd, runs[True].sd)


@pytest.mark.parametrize("key, value, rule", [
    ("explore_pick", "middle", "use one of "), ("ties", "middle", "use one of "),
    ("epsilon", 1.5, "must lie in [0, 1]"), ("levels", 1, "must lie in [2, "),
    ("convergence", "sometimes", "use one of "), ("patience", -1, "must lie in [0, ")])
def test_rejects_bad_settings(small_problem, key, value, rule):
    """Refused by make_solver (--set, settings files) and by the solve (settings built in Python),
    both naming the setting, its bad value and the rule it breaks."""
    said = f"setting {key} = {value!r}: {rule}"
    with pytest.raises(SettingsError, match=re.escape(said)):
        make_solver("iavrl-plus", {key: value})
    cls = solver_class("iavrl-plus")
    sol = cls(dataclasses.replace(cls.Settings(), **{key: value})).solve(small_problem)
    assert sol.status == "failed", (sol.status, sol.reason)
    assert sol.reason.startswith(said), sol.reason
    assert np.all(np.isnan(sol.sd))
