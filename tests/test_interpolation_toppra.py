"""The toppra solver under the interpolation scheme: its profile holds every segment's rows at both
ends (far end with the coefficients of the piece behind), it is exact on the convex scenario (in
agreement with reachability and ni-like), a conservative approximation on the full one; toppra's
own interpolation discretisation is used exactly where it fits (no junction on the grid)."""

import dataclasses

import numpy as np
import pytest
from toppra.constraint import canlinear_colloc_to_interpolate

from conftest import ONE_JOINT, both_end_residuals
from totp_bench.evaluation.metrics import execution_time
from totp_bench.problem.scenario import Scenario, build
from totp_bench.solvers import make_solver
from totp_bench.solvers.toppra_ import affine_rows, run_toppra, scheme_rows

TOL = 1e-6  # rows are scaled O(1)


def T_of(sol):
    return execution_time(sol.s, sol.sd)


def residuals(p, sd):
    """Max residual of the ahead and behind rows without the speed rows (toppra holds those with
    its own LP slack, checked separately)."""
    return both_end_residuals(p, sd, include_velocity=False)


@pytest.fixture(scope="module")
def small(small_problem):
    return {"full": small_problem.variant(scheme="interpolation"),
            "convex": small_problem.variant(torque="constant", friction="coulomb", scheme="interpolation")}


@pytest.fixture(scope="module")
def solved(small):
    return {k: make_solver("toppra").solve(p) for k, p in small.items()}


@pytest.mark.parametrize("key", ["convex", "full"])
def test_ok_and_holds_both_ends(key, small, solved):
    p, sol = small[key], solved[key]
    assert sol.ok and sol.extras["scheme"] == "interpolation"
    assert "stacked" in sol.extras["toppra_discretization"]   # the uniform grid has the junctions
    near, far = residuals(p, sol.sd)
    assert near <= TOL and far <= TOL, (near, far)
    assert np.all(sol.sd**2 <= p.sd_velocity_limit**2 * (1 + TOL))   # toppra LP slack ~1e-7


def test_convex_is_exact_and_agrees(small, solved):
    p, sol = small["convex"], solved["convex"]
    gap = sol.extras["optimality_gap"]
    assert sol.exact and sol.status == ("optimal" if gap <= 1e-7 else "feasible") and gap > -1e-9
    ni = make_solver("ni-like").solve(p)                       # the same greedy pass
    assert ni.ok and abs(T_of(sol) / T_of(ni) - 1) < 1e-4
    exact = make_solver("reachability").solve(p)               # the certified optimum: 0.23 % faster here
    assert exact.status == "optimal" and T_of(exact) <= T_of(sol) * (1 + 1e-9)
    assert T_of(sol) / exact.extras["T_lower_bound"] - 1 == pytest.approx(gap, rel=1e-6)


def test_full_small_against_reachability(small, solved):
    p, sol = small["full"], solved["full"]
    assert sol.status == "feasible" and not sol.exact
    T = sol.extras["T_per_pass"]
    assert all(b <= a for a, b in zip(T, T[1:]))
    reach = make_solver("reachability").solve(p)
    assert reach.ok, (reach.status, reach.reason)
    assert T_of(reach) * (1 - 1e-6) <= T_of(sol) <= T_of(reach) * 1.005


def test_full_reference_against_reachability(reference_problem):
    """527 selective points (junctions): conservative and within 0.5 % of reachability."""
    p = reference_problem.variant(scheme="interpolation")
    sol, reach = make_solver("toppra").solve(p), make_solver("reachability").solve(p)
    assert sol.status == "feasible" and reach.ok
    assert T_of(reach) * (1 - 1e-6) <= T_of(sol) <= T_of(reach) * 1.005
    near, far = residuals(p, sol.sd)
    assert near <= TOL and far <= TOL, (near, far)


def test_interpolation_is_no_faster_than_collocation_on_the_convex_case(small, solved):
    colloc = make_solver("toppra").solve(small["convex"].variant(scheme="collocation"))
    assert T_of(solved["convex"]) >= T_of(colloc) * (1 - 1e-9)


def test_toppra_own_interpolation_is_wrong_at_junctions(small):
    """Why the far rows are built here: toppra's own scheme (ahead q'' at i+1) breaks the behind rows."""
    p = small["convex"]
    a, b, c, xb = affine_rows(p.constraints.point_rows("ahead", speed=False), p, "mvc-tangent")
    sd = run_toppra(p, a, b, c, xb, True, "seidel")[0]
    assert residuals(p, sd)[1] > 1e-2


def test_stacked_rows_equal_toppra_own_without_junctions(small):
    """With behind = ahead the stacked constraint is toppra's canlinear_colloc_to_interpolate."""
    p = small["convex"]
    a, b, c, _ = affine_rows(p.constraints.point_rows("ahead", speed=False), p, "mvc-tangent")
    R = a.shape[1]
    own = canlinear_colloc_to_interpolate(a, b, c, np.eye(R), np.zeros(R), None, None, p.s, identical=True)
    for mine, theirs in zip(p.constraints.far_in_stage((a, b, c), (a, b, c)), own[:3]):
        np.testing.assert_array_equal(mine, theirs)


def test_no_junction_uses_toppra_own_interpolation(small):
    """A grid without junctions (behind rows = ahead rows) goes through toppra's Interpolation,
    with the same profile as the stacked constraint."""
    p = small["convex"]
    p = dataclasses.replace(p, c_left=p.c, qpp_left=p.qpp, g_left=p.g, _mvc=None)
    sol = make_solver("toppra").solve(p)
    assert sol.ok and sol.extras["toppra_discretization"] == "interpolation (toppra's own)"
    rows = p.constraints.point_rows("ahead", speed=False)
    assert scheme_rows(p, rows, p.constraints.point_rows("behind", speed=False), "mvc-tangent")[4]
    a, b, c, xb = affine_rows(rows, p, "mvc-tangent")
    sd = run_toppra(p, *p.constraints.far_in_stage((a, b, c), (a, b, c)), xb, False, "seidel")[0]
    np.testing.assert_allclose(sd, sol.sd, rtol=1e-10, atol=1e-12)
    one = build(Scenario(robot=str(ONE_JOINT), torque="constant", friction="none", discretisation="uniform",
                         points=60)).variant(scheme="interpolation")
    sol1 = make_solver("toppra").solve(one)
    assert sol1.status == "optimal" and sol1.extras["toppra_discretization"] == "interpolation (toppra's own)"
    assert max(residuals(one, sol1.sd)) <= TOL


@pytest.mark.parametrize("approximation", ["mvc-tangent", "velocity-bound"])
def test_far_rows_affine_bound_at_the_far_point(small, approximation):
    """The far block of stage i bounds the true behind rows of point i+1 over 0 <= x_{i+1} <= X_{i+1},
    for any u_i (a' u + b' x_i + c' = a u + b x_{i+1} + c), and for the re-tangent x_star too."""
    p = small["full"]
    rows, behind = p.constraints.point_rows("ahead", speed=False), p.constraints.point_rows("behind", speed=False)
    al, be, ga, de, _ = behind
    R = al.shape[1]
    x_star = np.linspace(0.1, 4.0, p.N)
    for xs in (None, x_star):
        a, b, c, xbound, interp = scheme_rows(p, rows, behind, approximation, xs)
        assert not interp and a.shape[1] == 2 * R
        af, bf, cf = a[:-1, R:], b[:-1, R:], c[:-1, R:]
        X = (xbound[:, 1] if xbound is not None else p.sd_velocity_limit ** 2)[1:, None]
        d = np.diff(p.s)[:, None]
        for u in (-50.0, 0.0, 50.0):
            for frac in np.linspace(0.0, 1.0, 11):
                x1 = frac * X
                x0 = x1 - 2 * d * u
                affine = af * u + bf * x0 + cf
                true = al[1:] * u + be[1:] * x1 + ga[1:] * np.sqrt(x1) + de[1:]
                assert np.all(affine >= true - 1e-9)
        if xs is not None:   # re-tangent: exact at the far point's own x*_{i+1} (u = 0: x_i = x_{i+1})
            x1 = x_star[1:, None]
            gap = bf * x1 + cf - (be[1:] * x1 + ga[1:] * np.sqrt(x1) + de[1:])
            np.testing.assert_allclose(gap[(ga[1:] > 0)], 0.0, atol=1e-9)


def test_velocity_bound_first_pass_holds_both_ends(small):
    p = small["full"]
    sol = make_solver("toppra", {"approximation": "velocity-bound", "passes": 1}).solve(p)
    assert sol.ok
    assert max(residuals(p, sol.sd)) <= TOL
    assert T_of(sol) >= T_of(make_solver("toppra").solve(p)) * (1 - 1e-9)
