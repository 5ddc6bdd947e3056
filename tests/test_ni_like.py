"""NI-like and NIGM: closed form, monotonicity in the torque mode, grid restriction."""

import numpy as np
import pytest

from totp_bench.evaluation import check_profile, metrics
from totp_bench.evaluation.metrics import execution_time
from totp_bench.problem.scenario import Scenario, build
from totp_bench.solvers import make_solver
from conftest import ONE_JOINT


def test_one_joint_closed_form_constant_torque():
    """No gravity, constant limit, rest to rest: T = 2 sqrt(L I / tau)."""
    pr = build(Scenario(robot=str(ONE_JOINT), torque="constant", friction="none", discretisation="uniform", points=500))
    sol = make_solver("ni-like").solve(pr)
    assert sol.status == "feasible"
    L, inertia, tau = 2.0, 0.5, 10.0
    assert execution_time(sol.s, sol.sd) == pytest.approx(2 * np.sqrt(L * inertia / tau), rel=5e-3)


def test_reference_times_are_pinned(problems):
    """Regression: NI-like on the reference case (527 selective points, full friction).
    Tolerance 1e-4 relative: a change beyond it is a change of model or algorithm (the velocity
    reversals among the selective points moved the continuous-mode T from 0.64793 to 0.64785)."""
    T = {m: metrics(make_solver("ni-like").solve(problems[m])).execution_time for m in problems}
    assert T["constant"] == pytest.approx(0.42169, rel=1e-4)
    assert T["speed-dependent"] == pytest.approx(0.42239, rel=1e-4)
    assert T["continuous"] == pytest.approx(0.64785, rel=1e-4)
    assert T["constant"] <= T["speed-dependent"] <= T["continuous"]


def test_ni_like_holds_the_limits_at_grid_points(problems):
    pr = problems["speed-dependent"]
    sol = make_solver("ni-like").solve(pr)
    rep = check_profile(pr.robot, pr.path, sol.s, sol.sd, pr.torque, pr.friction)
    assert rep.max_grid_violation_pct < 1e-4
    assert np.all(sol.sd <= pr.mvc + 1e-12)


@pytest.mark.parametrize("mode", ["constant", "speed-dependent"])
def test_nigm_is_a_grid_restriction_of_ni_like(problems, mode):
    pr = problems[mode]
    ni = metrics(make_solver("ni-like").solve(pr))
    prev = np.inf
    for M in (500, 1000, 2000):
        sol = make_solver("nigm", {"levels": M}).solve(pr)
        assert sol.ok
        lv = sol.sd / sol.extras["delta"]
        np.testing.assert_allclose(lv, np.round(lv), atol=1e-9)   # on the grid
        T = metrics(sol).execution_time
        assert ni.execution_time <= T <= prev + 1e-12              # never faster, refines with M
        prev = T
    assert prev == pytest.approx(ni.execution_time, rel=2e-3)


def test_checker_sees_a_violating_profile(problems):
    """The checker must be able to fail: 5 % above the MVC violates at grid points."""
    pr = problems["speed-dependent"]
    sol = make_solver("ni-like").solve(pr)
    rep = check_profile(pr.robot, pr.path, sol.s, sol.sd * 1.05, pr.torque, pr.friction)
    assert rep.max_grid_violation_pct > 1.0
