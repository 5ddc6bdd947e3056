"""The SOCP, SCP and NLP solvers (issue 3; methods.md sections 4-6) on the reference problems.

The convex scenario (constant torque, Coulomb friction) is solved exactly by all three; on the full
scenario (speed-dependent torque, full friction) the socp is a conservative approximation and scp
and casadi solve it exactly (local optima). Closed forms on the one-joint robot, the independent
checker at the grid points, the SCP history, the stall handling and infeasible input."""

import numpy as np
import pytest
from scipy.optimize import brentq

from conftest import ONE_JOINT, scaled_limits
from totp_bench.evaluation import check_profile
from totp_bench.evaluation.metrics import execution_time
from totp_bench.problem.scenario import Scenario, build
from totp_bench.solvers import make_solver
from totp_bench.solvers._convex import ConvexModel

SOLVERS = ("socp", "scp", "casadi")
SCENARIOS = ("convex", "full")

# the one-joint robot (tests/data/one_joint): inertia 0.5 about z, no friction, path 0 -> 2 rad
INERTIA, TAU0, LENGTH = 0.5, 10.0, 2.0
SLOPE = 8.0 / (600 * 2 * np.pi / 60)     # the acceleration curve: 10 N m at rest, 2 N m at 600 rpm


def T(sol):
    return execution_time(sol.s, sol.sd)


def rel(a, b):
    return abs(a - b) / b


@pytest.fixture(scope="module")
def scenario_problems(convex, reference_problem):
    """The convex scenario (conftest's session fixture, built once) and the full reference one."""
    return {"convex": convex, "full": reference_problem}


@pytest.fixture(scope="module")
def solved(scenario_problems):
    """{(scenario, solver): Solution} for NI-like and the three solvers (socp first: it compiles)."""
    return {(sc, name): make_solver(name).solve(p) for sc, p in scenario_problems.items()
            for name in ("ni-like",) + SOLVERS}


@pytest.fixture(scope="module")
def one_joint():
    common = dict(robot=str(ONE_JOINT), friction="none", discretisation="uniform", points=500)
    return {"constant": build(Scenario(torque="constant", **common)),
            "speed-dependent": build(Scenario(torque="speed-dependent", **common))}


@pytest.fixture(scope="module")
def one_joint_solved(one_joint):
    return {(torque, name): make_solver(name).solve(p) for torque, p in one_joint.items() for name in SOLVERS}


def test_convex_scenario_all_three_agree_exactly(solved):
    Ts = {name: T(solved["convex", name]) for name in SOLVERS}
    for name in SOLVERS:
        sol = solved["convex", name]
        assert sol.status == "optimal" and sol.exact, (name, sol.status, sol.reason)
        for other in SOLVERS:
            assert rel(Ts[name], Ts[other]) < 1e-4, Ts
        assert rel(Ts[name], T(solved["convex", "ni-like"])) < 5e-3, Ts
    assert solved["convex", "socp"].extras["approximation"].startswith("none")


def test_full_scenario_exact_solvers_agree_and_the_approximation_is_not_faster(solved):
    T_ni, T_socp, T_scp, T_nlp = (T(solved["full", n]) for n in ("ni-like", "socp", "scp", "casadi"))
    assert rel(T_scp, T_nlp) < 1e-4
    assert rel(T_scp, T_ni) < 5e-3 and rel(T_nlp, T_ni) < 5e-3
    assert T_scp <= T_socp * (1 + 1e-9)
    socp = solved["full", "socp"]
    assert socp.status == "feasible" and not socp.exact and socp.extras["approximation"] == "mvc-tangent"
    for name in ("scp", "casadi"):
        assert solved["full", name].exact and solved["full", name].status == "optimal"


@pytest.mark.parametrize("scenario", SCENARIOS)
@pytest.mark.parametrize("name", SOLVERS)
def test_solution_holds_the_limits_at_grid_points(solved, scenario_problems, scenario, name):
    sol, p = solved[scenario, name], scenario_problems[scenario]
    assert sol.sd[0] == 0 and sol.sd[-1] == 0 and np.all(sol.sd[1:-1] > 0)
    rep = check_profile(p.robot, p.path, sol.s, sol.sd, p.torque, p.friction)
    assert rep.max_grid_violation_pct < 1e-4, rep.grid_torque_pct


def test_scp_history_is_non_increasing_from_the_socp_start(solved):
    sol = solved["full", "scp"]
    hist = np.array(sol.extras["history"])
    assert sol.extras["converged"] and sol.extras["iterations"] >= 1
    assert np.all(np.diff(hist) <= 0), hist
    assert hist[0] == pytest.approx(T(solved["full", "socp"]), rel=1e-12)
    assert hist[-1] == pytest.approx(T(sol), rel=1e-12)


def test_socp_is_compiled_once_per_problem(scenario_problems, solved):
    again = make_solver("socp").solve(scenario_problems["full"])
    assert again.extras["compiled_from_cache"]
    np.testing.assert_array_equal(again.sd, solved["full", "socp"].sd)


@pytest.mark.parametrize("scheme", ("collocation", "interpolation"))
def test_conic_data_are_the_rows_the_cones_and_T(scenario_problems, solved, scheme):
    """Clarabel's data (A, h, q) at a profile x = (b, c, e) = (sd^2, sd, 1 / (c_k + c_{k+1})): the
    rows' slacks h - A x are minus the rows' left-hand sides, with t0 + t1 b for sqrt(b) where
    gamma > 0, the cone slacks are (b + 1, b - 1, 2 c) and (e + y, e - y, 2), and q'x is T; the
    tangent entries are refilled, not accumulated, by a second solve's coefficients."""
    p = scenario_problems["full"]
    p = p if scheme == "collocation" else p.variant(scheme=scheme)
    rows = p.constraints.blocks
    model = ConvexModel(rows)
    sd = solved["full", "socp"].sd
    b, N = sd**2, p.N
    e = 1.0 / (sd[:-1] + sd[1:])
    x = np.concatenate([b[1:-1], sd[1:-1], e])
    rng = np.random.default_rng(3)
    M = rows.shape[0]
    for _ in range(2):
        t0, t1 = rng.uniform(0.1, 2.0, M), rng.uniform(0.1, 2.0, M)
        A, h = model.data(t0, t1)
        slack = h - A @ x
        approx = rows.gamma * ((t0 + t1 * b[rows.pt])[:, None] - sd[rows.pt][:, None])
        lhs = rows.residuals(sd) + np.where(rows.approximated, approx, 0.0)
        np.testing.assert_allclose(slack[model.row_slice], -lhs.ravel(), atol=1e-9)
    cones = slack[model.row_slice.stop:]
    np.testing.assert_allclose(cones[:3 * (N - 2)].reshape(-1, 3),
                               np.column_stack([b[1:-1] + 1, b[1:-1] - 1, 2 * sd[1:-1]]), atol=1e-12)
    y = sd[:-1] + sd[1:]
    np.testing.assert_allclose(cones[3 * (N - 2):].reshape(-1, 3), np.column_stack([e + y, e - y, np.full(N - 1, 2.0)]),
                               rtol=1e-12, atol=1e-12)
    assert model.q @ x == pytest.approx(T(solved["full", "socp"]), rel=1e-12)


def test_conic_data_grow_linearly_with_N(reference_problem):
    """The cause of issue 23's N^1.9 memory is gone: rows and nonzeros of the conic data per point
    are the same on the first 100 points and on all 527 (no product of parameters and rows)."""
    sizes = []
    for p in (reference_problem.head(100), reference_problem):
        model = ConvexModel(p.constraints.blocks)
        sizes.append((model.m / p.N, model.nnz / p.N))
    assert sizes[1] == pytest.approx(sizes[0], rel=0.02), sizes


def test_velocity_limit_bound_is_more_conservative_than_the_mvc_tangent(scenario_problems, solved):
    vel = make_solver("socp", {"approximation": "velocity-limit"}).solve(scenario_problems["full"])
    assert vel.status == "feasible" and not vel.exact
    assert T(vel) >= T(solved["full", "socp"]) >= T(solved["full", "scp"])


def test_one_joint_constant_torque_closed_form(one_joint_solved):
    exact = 2.0 * np.sqrt(LENGTH * INERTIA / TAU0)   # bang-bang, half the path each
    for name in SOLVERS:
        assert rel(T(one_joint_solved["constant", name]), exact) < 5e-3, name


def linear_torque_time():
    """Rest to rest with |tau| <= tau0 - k w: I w dw/dq = tau0 - k w while accelerating (braking
    mirrors it), so q(w) = (I/k) (-w - (tau0/k) ln(1 - k w / tau0)); the switch speed w* has
    q(w*) = L/2 and T = 2 (I/k) ln(tau0 / (tau0 - k w*))."""
    def half(w):
        return INERTIA / SLOPE * (-w - TAU0 / SLOPE * np.log(1.0 - SLOPE * w / TAU0)) - LENGTH / 2
    w_star = brentq(half, 1e-9, 0.999 * TAU0 / SLOPE)
    return 2.0 * INERTIA / SLOPE * np.log(TAU0 / (TAU0 - SLOPE * w_star))


def test_one_joint_linear_torque_closed_form(one_joint_solved):
    exact = linear_torque_time()
    for name in ("scp", "casadi"):
        sol = one_joint_solved["speed-dependent", name]
        assert sol.exact and rel(T(sol), exact) < 5e-3, (name, T(sol), exact)
    approx = one_joint_solved["speed-dependent", "socp"]
    assert not approx.exact and T(approx) >= T(one_joint_solved["speed-dependent", "scp"])


@pytest.mark.parametrize("name", ("socp", "scp"))
def test_infeasible_input_is_reported_with_the_s(reference_problem, name):
    sol = make_solver(name).solve(scaled_limits(reference_problem, 0.05))
    assert sol.status == "infeasible" and "s = " in sol.reason
    assert np.all(np.isnan(sol.sd))


def test_socp_stalled_solve_is_checked_not_trusted(scenario_problems):
    sol = make_solver("socp", {"clarabel_max_iter": 3}).solve(scenario_problems["full"])
    assert sol.status == "failed" and "MaxIterations" in sol.reason
    assert sol.extras["clarabel_status"] == "MaxIterations"


def test_scp_stops_at_max_iter_as_feasible(scenario_problems, solved):
    sol = make_solver("scp", {"max_iter": 1}).solve(scenario_problems["full"])
    assert sol.status == "feasible" and not sol.extras["converged"]
    assert len(sol.extras["history"]) == 2
    assert T(sol) <= T(solved["full", "socp"])
