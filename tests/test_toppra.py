"""The toppra solver: the package on the problem's own gridpoints and rows; exact (and in agreement
with the reachability solver) on the convex scenario, a labelled conservative inner approximation
that holds the true limits on the full one."""

import math

import numpy as np
import pytest

from conftest import ONE_JOINT, scaled_limits
from totp_bench.evaluation import check_profile
from totp_bench.evaluation.metrics import execution_time
from totp_bench.problem.scenario import Scenario, build
from totp_bench.solvers import make_solver
from totp_bench.solvers.toppra_ import GridPath, affine_rows


def T_of(sol):
    return execution_time(sol.s, sol.sd)



@pytest.fixture(scope="module")
def solved(convex, reference_problem):
    """(toppra, reachability) solutions on the convex and the full reference scenario."""
    return {key: (make_solver("toppra").solve(p), make_solver("reachability").solve(p))
            for key, p in (("convex", convex), ("full", reference_problem))}


def test_convex_is_exact_and_agrees_with_reachability(solved, convex):
    """toppra solves the exact rows here, but its greedy pass is not the optimum on the reference
    grid (the greedy condition fails at a few points): its status says so, with the gap to the
    certified bound (reachability.proven)."""
    tp, reach = solved["convex"]
    assert tp.exact and "approximation" not in tp.extras
    gap = tp.extras["optimality_gap"]
    assert tp.status == ("optimal" if gap <= 1e-7 else "feasible") and gap > -1e-9
    assert tp.status == "feasible" and "not proven" in tp.reason      # measured: gap 2e-7 here
    assert reach.status == "optimal" and T_of(reach) <= T_of(tp) * (1 + 1e-9)
    assert abs(T_of(tp) / T_of(reach) - 1) < 1e-4
    ni = make_solver("ni-like").solve(convex)
    assert abs(T_of(tp) / T_of(ni) - 1) < 5e-3


def test_full_is_a_labelled_conservative_approximation(solved):
    tp, reach = solved["full"]
    assert tp.status == "feasible" and not tp.exact
    assert "inner approximation" in tp.extras["approximation"] and "tau" in tp.extras["approximation"]
    assert T_of(tp) >= T_of(reach) * (1 - 1e-6)
    T = tp.extras["T_per_pass"]
    assert all(b <= a for a, b in zip(T, T[1:]))


@pytest.mark.parametrize("key", ["convex", "full"])
def test_holds_the_true_limits_at_the_grid_points(key, solved, convex, reference_problem):
    p = convex if key == "convex" else reference_problem
    sol = solved[key][0]
    rep = check_profile(p.robot, p.path, sol.s, sol.sd, p.torque, p.friction)
    assert rep.max_grid_violation_pct < 1e-4, rep.grid_torque_pct


def test_first_pass_velocity_bound_is_conservative(reference_problem, solved):
    sol = make_solver("toppra", {"approximation": "velocity-bound", "passes": 1}).solve(reference_problem)
    assert sol.status == "feasible"
    assert T_of(sol) >= T_of(solved["full"][0]) * (1 - 1e-9)
    rep = check_profile(reference_problem.robot, reference_problem.path, sol.s, sol.sd,
                        reference_problem.torque, reference_problem.friction)
    assert rep.max_grid_violation_pct < 1e-4


@pytest.mark.parametrize("approximation", ["mvc-tangent", "velocity-bound"])
def test_affine_rows_bound_the_true_rows(reference_problem, approximation):
    """Every affine row lies above its true row wherever toppra may go (0 <= x <= X_k)."""
    p = reference_problem
    rows = p.constraints.point_rows("ahead", speed=False)
    alpha, beta, gamma, delta, _ = rows
    a, b, c, xbound = affine_rows(rows, p, approximation)
    assert np.array_equal(a, alpha)
    X = (xbound[:, 1] if xbound is not None else p.sd_velocity_limit**2)[:, None]
    for frac in np.linspace(0.0, 1.0, 11):
        x = frac * X
        assert np.all(b * x + c >= beta * x + gamma * np.sqrt(x) + delta - 1e-12)


def test_one_joint_constant_torque_closed_form():
    p = build(Scenario(robot=str(ONE_JOINT), torque="constant", friction="none", discretisation="uniform", points=500))
    sol = make_solver("toppra").solve(p)
    assert sol.status == "optimal"
    assert abs(T_of(sol) / (2 * math.sqrt(2.0 * 0.5 / 10.0)) - 1) < 5e-3


@pytest.mark.parametrize("key", ["convex", "full"])
def test_scaled_limits_are_infeasible_with_the_s(key, convex, reference_problem):
    sol = make_solver("toppra").solve(scaled_limits(convex if key == "convex" else reference_problem, 0.05))
    assert sol.status == "infeasible" and "s = " in sol.reason


def test_grid_path_is_the_problem_at_its_points(convex):
    path = GridPath(convex)
    np.testing.assert_array_equal(path(convex.s[[0, 7, -1]], 1), convex.qp[[0, 7, -1]])
    assert path.dof == convex.n and list(path.path_interval) == [convex.s[0], convex.s[-1]]
    with pytest.raises(ValueError):
        path(np.array([0.5 * (convex.s[0] + convex.s[1])]))


def test_bad_settings_fail_cleanly(convex):
    from totp_bench.errors import SettingsError
    from totp_bench.solvers import solver_class
    with pytest.raises(SettingsError, match="setting approximation = 'none'"):
        make_solver("toppra", {"approximation": "none"})
    with pytest.raises(SettingsError, match="setting passes = 0: must lie in"):
        make_solver("toppra", {"passes": 0})
    cls = solver_class("toppra")
    sol = cls(cls.Settings(approximation="none")).solve(convex)
    assert sol.status == "failed" and "approximation" in sol.reason
