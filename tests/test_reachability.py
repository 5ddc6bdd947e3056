"""The exact reachability solver: the controllable sets (both ends, by root walks), the greedy pass
and its optimality check, agreement with NI-like and the closed forms, infeasible input."""

import dataclasses
import math

import numpy as np
import pytest
from hypothesis import given, settings, strategies as st
from scipy.optimize import brentq

from conftest import ONE_JOINT, scaled_limits
from totp_bench.evaluation import check_profile
from totp_bench.evaluation.metrics import execution_time
from totp_bench.problem.scenario import Scenario, build
from totp_bench.solvers import make_solver
from totp_bench.solvers import _controllable as R

I_ONE, L_ONE, TAU0 = 0.5, 2.0, 10.0            # tests/data/one_joint: inertia, path length, peak torque
K_ONE = 8.0 / (600 * 2 * math.pi / 60)          # slope of its acceleration curve [N m s/rad]


def T_of(sol):
    return execution_time(sol.s, sol.sd)



@pytest.fixture(scope="module")
def solved(convex, reference_problem):
    """(reachability, NI-like) solutions on the convex and the full reference scenario."""
    out = {}
    for key, p in (("convex", convex), ("full", reference_problem)):
        out[key] = (make_solver("reachability").solve(p), make_solver("ni-like").solve(p))
    return out


def one_joint(torque):
    return build(Scenario(robot=str(ONE_JOINT), torque=torque, friction="none", discretisation="uniform", points=500))


# --- the reference scenarios ---------------------------------------------------------------
@pytest.mark.parametrize("key", ["convex", "full"])
def test_reference_within_half_a_percent_of_ni_like_and_not_slower(key, solved):
    reach, ni = solved[key]
    assert reach.ok and reach.exact, reach.reason
    assert abs(T_of(reach) / T_of(ni) - 1) < 5e-3
    assert T_of(reach) <= T_of(ni) * (1 + 1e-6)


@pytest.mark.parametrize("key", ["convex", "full"])
def test_reference_holds_the_limits_at_the_grid_points(key, solved, convex, reference_problem):
    p = convex if key == "convex" else reference_problem
    sol = solved[key][0]
    rep = check_profile(p.robot, p.path, sol.s, sol.sd, p.torque, p.friction)
    assert rep.max_grid_violation_pct < 1e-4, rep.grid_torque_pct


@pytest.mark.parametrize("key", ["convex", "full"])
def test_profile_lies_in_the_controllable_sets(key, solved):
    sol = solved[key][0]
    K, x = sol.extras["controllable_sets"], sol.sd**2
    assert K[-1, 0] == K[-1, 1] == 0.0
    assert np.all(K[:, 0] <= x * (1 + 1e-9)) and np.all(x <= K[:, 1] * (1 + 1e-9))


def test_unproven_greedy_steps_are_reported_with_a_bound(convex):
    """On the reference grid the greedy pass leaves the MVC where u_hi falls steeply (near-zero
    inertia rows): the condition fails there. The greedy pass alone (exact = False, TOPP-RA's
    answer) returns its profile as feasible with the s named and a certified lower bound."""
    sol = make_solver("reachability", {"exact": False}).solve(convex)
    assert sol.extras["unproven_s"].size > 0
    assert sol.status == "feasible" and "s = " in sol.reason
    assert f"{sol.extras['unproven_s'][0]:.6f}" in sol.reason
    assert sol.extras["T_lower_bound"] <= T_of(sol)
    assert 0 < sol.extras["optimality_gap"] < 1e-3


def test_the_interior_point_closes_the_gap_with_a_certificate(convex, solved):
    """By default the unproven greedy profile is re-optimised (solvers/_kkt.py) and the Lagrangian
    certificate proves it optimal: its lower bound meets T within opt_tol, and the greedy T is
    above it."""
    sol = solved["convex"][0]
    greedy = make_solver("reachability", {"exact": False}).solve(convex)
    assert sol.status == "optimal", sol.reason
    assert sol.extras["T_lower_bound"] <= T_of(sol) <= sol.extras["T_lower_bound"] * (1 + 1e-9)
    assert T_of(sol) < T_of(greedy) and sol.extras["greedy_T"] == pytest.approx(T_of(greedy), rel=1e-12)


def test_strict_mode_fails_where_the_greedy_condition_fails(convex):
    sol = make_solver("reachability", {"greedy_failure": "failed", "exact": False}).solve(convex)
    assert sol.status == "failed" and "greedy-optimality condition" in sol.reason and "s = " in sol.reason


# --- closed forms on the one-joint robot ---------------------------------------------------
def falling_torque_time():
    """Rest to rest under |tau| <= tau0 - k |w| (accelerate, then brake symmetrically): the
    switch speed W covers half the path, theta(W) = I (-W/k - tau0/k^2 ln(1 - k W / tau0))."""
    theta = lambda W: I_ONE * (-W / K_ONE - TAU0 / K_ONE**2 * math.log(1 - K_ONE * W / TAU0))
    W = brentq(lambda W: theta(W) - L_ONE / 2, 1e-9, TAU0 / K_ONE * (1 - 1e-12))
    return 2 * I_ONE / K_ONE * math.log(TAU0 / (TAU0 - K_ONE * W))


@pytest.mark.parametrize("torque, exact", [("constant", 2 * math.sqrt(L_ONE * I_ONE / TAU0)),
                                           ("speed-dependent", falling_torque_time())])
def test_one_joint_closed_forms(torque, exact):
    sol = make_solver("reachability").solve(one_joint(torque))
    assert sol.status == "optimal", sol.reason
    assert abs(T_of(sol) / exact - 1) < 5e-3


# --- infeasible input ----------------------------------------------------------------------
def test_scaled_limits_are_infeasible_with_the_s(reference_problem):
    sol = make_solver("reachability").solve(scaled_limits(reference_problem, 0.05))
    assert sol.status == "infeasible" and "s = " in sol.reason


def test_offset_above_the_limit_cannot_start_from_rest():
    """A constant offset torque above the limit: states exist (decelerating), but none at rest
    that can speed up, so K_0 excludes 0."""
    p = one_joint("constant")
    bad = dataclasses.replace(p, g=p.g + 1.1 * TAU0, _mvc=None)
    sol = make_solver("reachability").solve(bad)
    assert sol.status == "infeasible" and "start from rest" in sol.reason and "s = 0.000000" in sol.reason


def test_rows_and_kernel_disagreement_is_reported():
    p = one_joint("constant")
    sol = make_solver("reachability").solve(dataclasses.replace(p, lim_T=p.lim_T * 0.9, _mvc=None))
    assert sol.status == "failed" and "disagree" in sol.reason and "s = " in sol.reason


# --- the kernels -----------------------------------------------------------------------------
def test_both_ends_of_the_controllable_set():
    """Four points, |u| <= 10, Delta = 0.01, x >= 0.3 required at point 1: K_2 = [0, 0.2],
    K_1 = [0.3, 0.4], K_0 = [0.1, 0.6] exactly, so the path cannot start from rest."""
    d = 0.01
    s = d * np.arange(4.0)
    alpha = np.tile([1.0, -1.0, 0.0], (4, 1))
    beta = np.zeros((4, 3))
    delta = np.tile([-10.0, -10.0, -1.0], (4, 1))
    beta[1, 2], delta[1, 2] = -1.0, 0.3                  # 0.3 - x <= 0 at point 1
    tables = R.row_tables((alpha, beta, np.zeros_like(beta), delta))
    lo, hi, k, code = R.controllable_sets(s, np.full(4, 100.0), tables, 1e-12, 50)
    assert k == -1 and code == R.OK
    np.testing.assert_allclose(lo**2, [0.1, 0.3, 0.0, 0.0], atol=1e-12)
    np.testing.assert_allclose(hi**2, [0.6, 0.4, 0.2, 0.0], atol=1e-12)
    _, kf, code, _, _ = R.greedy_forward(s, lo, hi, tables, 1e-12, one_joint("constant").kernel_args)
    assert kf == 0 and code == R.START


def test_covering_sweep():
    """min of y^2 + 2 dk P_p(y) over two upper rows: P_1 = 1 - y (falls), P_2 = 10 (flat) with
    dk = 0.5: R = min(y^2 - y + 1, y^2 + 10); level 1 is reached on [0, 1] only."""
    up = np.zeros((1, 2, 3))
    up[0, 0] = [0.0, -1.0, 1.0]
    up[0, 1] = [0.0, 0.0, 10.0]
    nup = np.array([2])
    assert R._covered(0, 0.0, 1.0, 1.0 + 1e-12, 0.5, up, nup)
    assert not R._covered(0, 0.0, 1.2, 1.0 + 1e-12, 0.5, up, nup)
    assert R._greedy_ok(0, 1.0, 0.0, 0, 0.5, up, nup, 1e-12)       # R(1) = 1 = R(0), dip between
    assert not R._greedy_ok(0, 0.4, 0.0, 0, 0.5, up, nup, 1e-12)   # R(0) = 1 > R(0.4) = 0.76


coef = st.floats(-50, 50, allow_nan=False, allow_infinity=False, allow_subnormal=False)  # a subnormal a overflows the roots


@settings(max_examples=200, deadline=None)
@given(st.lists(st.tuples(coef, coef, coef), min_size=1, max_size=4), st.floats(0, 5), st.floats(0, 5),
       st.floats(-100, 100), st.floats(0.001, 0.5))
def test_covering_sweep_is_sound(rows, a, w, level, dk):
    """Whenever the sweep says covered, R = min_p (y^2 + 2 dk P_p) <= level on dense samples."""
    up = np.array([rows], float)
    nup = np.array([len(rows)])
    if not R._covered(0, a, a + w, level, dk, up, nup):
        return
    t = np.linspace(a, a + w, 4001)
    Rt = np.min([(1 + 2 * dk * p2) * t * t + 2 * dk * p1 * t + 2 * dk * p0 for p2, p1, p0 in rows], axis=0)
    assert np.all(Rt <= level + 1e-6 * (1 + abs(level)))


@settings(max_examples=200, deadline=None)
@given(coef, coef, coef, st.floats(0.01, 20))
def test_root_walk_steps_are_exact(a, b, c, y):
    """From a y where the quadratic is violated, the step lands on a root and the quadratic stays
    positive over the whole step (so no admissible point is skipped)."""
    g = lambda t: (a * t + b) * t + c
    if g(y) <= 1e-9 * (1 + abs(a) * y * y + abs(b) * y + abs(c)):
        return
    for r, inside in ((R._root_below(a, b, c, y), lambda t, r: (t > r) & (t <= y)),
                      (R._root_above(a, b, c, y), lambda t, r: (t >= y) & (t < r))):
        if not math.isfinite(r) or r < 0:
            lo_, hi_ = (0.0, y) if r < 0 else (y, y + 100.0)
            t = np.linspace(lo_, hi_, 2001)
            assert np.all(g(t) > -1e-9 * (1 + abs(a) * t * t + abs(b) * t + abs(c)))
            continue
        assert abs(g(r)) <= 1e-9 * (1 + abs(a) * r * r + abs(b) * abs(r) + abs(c))
        t = np.linspace(min(r, y), max(r, y), 2001)[1:-1]
        assert np.all(g(t[inside(t, r)]) > -1e-9)


# --- the exact optimum where the greedy pass is not optimal (solvers/_kkt.py) -----------------
PUMA_CORNERS = dict(robot="puma560", path="puma560_tight_blends", discretisation="uniform", points=60)


@pytest.fixture(scope="module")
def greedy_failing(small_problem):
    """Problems where the greedy-optimality condition fails, with the T pinned from this solver
    (casadi agrees to 1e-8) and how far the greedy pass alone is above it (measured): PUMA 60-point
    corners (4.8 % / 4.1 %), UR5 triangle at 200 points (1.1e-4), xArm 7 square at 60 points
    (4.2 %), and the uniform 60-point reference."""
    corners = dict(PUMA_CORNERS)
    return {"puma-convex": (build(Scenario(**corners, torque="constant", friction="none")), 1.2476714945, 0.04),
            "puma-full": (build(Scenario(**corners)), 1.2681647168, 0.04),
            "ur5-triangle": (build(Scenario(robot="ur5", path="ur5_triangle",
                                            discretisation="uniform", points=200)), 0.500063025748, 1e-4),
            "xarm7-square": (build(Scenario(robot="xarm7", path="xarm7_square",
                                            discretisation="uniform", points=60)), 0.830245496579, 0.04),
            "reference-60": (small_problem, None, 0.0)}


@pytest.mark.parametrize("case", ["puma-convex", "puma-full", "ur5-triangle", "xarm7-square", "reference-60"])
def test_exact_reachability_equals_casadi_and_is_certified(case, greedy_failing):
    problem, pinned, greedy_excess = greedy_failing[case]
    greedy = make_solver("reachability", {"exact": False}).solve(problem)
    sol = make_solver("reachability").solve(problem)
    ref = make_solver("casadi").solve(problem)
    assert greedy.extras["unproven_s"].size > 0                      # the greedy pass is not proven here
    assert sol.status == "optimal", sol.reason
    assert abs(T_of(sol) / T_of(ref) - 1) < 1e-7, (T_of(sol), T_of(ref))
    assert sol.extras["T_lower_bound"] <= T_of(sol) <= sol.extras["T_lower_bound"] * (1 + 1e-9)
    assert T_of(sol) <= T_of(greedy)
    if pinned is not None:
        assert T_of(sol) == pytest.approx(pinned, rel=1e-9)
    assert T_of(greedy) > (1 + greedy_excess) * T_of(sol)
    rep = check_profile(problem.robot, problem.path, sol.s, sol.sd, problem.torque, problem.friction)
    assert rep.max_grid_violation_pct < 1e-6, rep.grid_torque_pct


def test_the_certificate_refuses_a_nonconvex_lagrangian():
    """One free speed y_1 between rests, one lower u-bound row at segment 0 with a large
    multiplier: its Hessian -lambda / Delta outweighs T's, so no bound is claimed."""
    from totp_bench.problem.constraints import StageRows
    from totp_bench.solvers._kkt import lagrangian_bound
    dl = np.array([0.01, 0.01])
    z = np.zeros(2)
    rows = StageRows(np.array([0, 1]), np.array([-1.0, 0.0]), z, z, z, z, np.array([-1.0, -1.0]))
    y = np.array([0.0, 1.0, 0.0])
    bound, convex = lagrangian_bound(y, np.array([1.0, 0.0]), np.zeros(3), np.full(3, 2.0), dl, 1.0, rows)
    assert not convex and bound == -math.inf
    bound, convex = lagrangian_bound(y, np.zeros(2), np.zeros(3), np.full(3, 2.0), dl, 1.0, rows)
    assert convex and bound <= 2 * 0.01 / 1.0 * 2


def test_select_rows_keeps_the_rows_of_stages_in_its_order(reference_problem):
    """polish reads the stage rows straight from the point rows (select_rows); with no margin it
    keeps every row, and those are constraints.stages(), the stage form's definition, bit for bit
    and in its order, under both schemes."""
    from totp_bench.solvers._kkt import select_rows
    for p in (reference_problem, reference_problem.variant(reference_problem.torque, reference_problem.friction,
                                                           "interpolation")):
        cons = p.constraints
        A, B, G, D = cons.point_rows("ahead")[:4]
        far = bool(cons.far)
        Ab, Bb, Gb, Db = cons.point_rows("behind")[:4] if far else (A, B, G, D)
        seg, cols = select_rows(p.mvc[None, :].clip(min=0.0), np.diff(p.s), A, B, G, D, Ab, Bb, Gb, Db, far,
                                np.full(p.N - 1, math.inf))
        ref = cons.stages()
        assert np.array_equal(seg, ref.seg)
        for got, want in zip(cols, ref[1:]):
            assert np.array_equal(got, want)
