"""The CasADi + IPOPT NLP solver (methods.md section 6): IPOPT statuses, warm starts, the
fallback to the warm start, the cached graph and infeasible input. Its agreement with socp/scp,
the closed forms and the checker are in test_convex_solvers.py."""

import numpy as np
import pytest

from conftest import ONE_JOINT, scaled_limits
from totp_bench.evaluation.metrics import execution_time
from totp_bench.problem.scenario import Scenario, build
from totp_bench.solvers import make_solver
from totp_bench.solvers.casadi_ import GRAPHS, solution_status


def T(sol):
    return execution_time(sol.s, sol.sd)


@pytest.fixture(scope="module")
def one_joint_speed():
    return build(Scenario(robot=str(ONE_JOINT), torque="speed-dependent", friction="none",
                          discretisation="uniform", points=200))


@pytest.fixture(scope="module")
def warm(reference_problem):
    return make_solver("casadi").solve(reference_problem)


def test_ipopt_status_mapping():
    assert solution_status("Solve_Succeeded") == "optimal"
    assert solution_status("Solved_To_Acceptable_Level") == "feasible"
    for st in ("Maximum_Iterations_Exceeded", "Infeasible_Problem_Detected", "Restoration_Failed"):
        assert solution_status(st) is None


def test_result_keeps_ipopt_status_and_warm_start(warm):
    assert warm.extras["ipopt_status"] == "Solve_Succeeded" and warm.status == "optimal"
    assert warm.extras["warm_start"] == "scp" and warm.extras["warm_start_status"] == "optimal"
    assert "local" in warm.extras["optimality"]
    assert warm.extras["max_row_violation"] <= 1e-8
    assert warm.build_time > 0 and warm.solve_time > 0


def test_cold_start_reaches_the_same_optimum(reference_problem, warm):
    cold = make_solver("casadi", {"warm_start": "none"}).solve(reference_problem)
    assert cold.status == "optimal" and cold.extras["warm_start"] == "none"
    assert abs(T(cold) - T(warm)) < 1e-4 * T(warm)


def test_socp_warm_start_reaches_the_same_optimum(one_joint_speed):
    a = make_solver("casadi", {"warm_start": "socp"}).solve(one_joint_speed)
    b = make_solver("casadi").solve(one_joint_speed)
    assert a.status == b.status == "optimal"
    assert abs(T(a) - T(b)) < 1e-6 * T(b)


def test_failed_ipopt_falls_back_to_the_warm_start(one_joint_speed):
    sol = make_solver("casadi", {"max_iter": 1}).solve(one_joint_speed)
    scp = make_solver("scp").solve(one_joint_speed)
    assert sol.extras["ipopt_status"] == "Maximum_Iterations_Exceeded"
    assert sol.status == "feasible" and "warm start" in sol.extras["fallback"]
    np.testing.assert_array_equal(sol.sd, scp.sd)


def test_graph_is_built_once_per_shape(one_joint_speed):
    """The second solve of the same shape reuses the graph the first one built: one cache entry,
    one miss then one hit, and the same profile (no wall-clock limit: a slow machine is no bug)."""
    GRAPHS.clear()
    misses, hits = GRAPHS.misses, GRAPHS.hits
    first = make_solver("casadi").solve(one_joint_speed)
    again = make_solver("casadi").solve(one_joint_speed)
    assert not first.extras["compiled_from_cache"] and again.extras["compiled_from_cache"]
    assert (GRAPHS.misses - misses, GRAPHS.hits - hits) == (1, 1)
    assert len(GRAPHS) == 1
    N, _, scheme, _ = GRAPHS.keys()[0]
    assert (N, scheme) == (one_joint_speed.N, "collocation")
    np.testing.assert_array_equal(again.sd, first.sd)


@pytest.mark.parametrize("warm_start", ("scp", "none"))
def test_infeasible_input_is_reported_with_the_s(reference_problem, warm_start):
    sol = make_solver("casadi", {"warm_start": warm_start}).solve(scaled_limits(reference_problem, 0.05))
    assert sol.status == "infeasible" and "s = " in sol.reason


def test_unknown_warm_start_is_a_failure_not_an_exception(one_joint_speed):
    from totp_bench.errors import SettingsError
    from totp_bench.solvers import solver_class
    with pytest.raises(SettingsError, match="setting warm_start = 'ni-like': use one of scp, socp, none"):
        make_solver("casadi", {"warm_start": "ni-like"})
    cls = solver_class("casadi")
    sol = cls(cls.Settings(warm_start="ni-like")).solve(one_joint_speed)
    assert sol.status == "failed" and "warm_start" in sol.reason
