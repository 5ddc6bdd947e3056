"""The SOCP, SCP and NLP solvers under the interpolation scheme (problem.py): each segment's rows
imposed at both of its ends with the segment's acceleration, the far end with the coefficients of
the piece behind the point. The row blocks (socp.Rows), the tangents per block, agreement with the
integration-type solvers, and both ends' rows checked independently from problem.rows."""

import numpy as np
import pytest

from totp_bench.problem.profile import execution_time
from totp_bench.problem.scenario import Scenario, build
from totp_bench.solvers import make_solver
from totp_bench.solvers.casadi_ import GRAPHS, nlp_data
from totp_bench.solvers._rows import Rows, tangent_bound
from conftest import both_end_residuals

SOLVERS = ("socp", "scp", "casadi")
INTEGRATION = ("reachability", "ni-like")
ROW_TOL = 1e-7


def T(sol):
    return execution_time(sol.s, sol.sd)


def rel(a, b):
    return abs(a - b) / b


@pytest.fixture(scope="module")
def small(robot, stadium):
    """60 uniform points (junctions snapped onto points), full scenario, both schemes."""
    p = build(Scenario(discretisation="uniform", points=60), robot=robot, path=stadium)
    return {"collocation": p, "interpolation": p.variant(scheme="interpolation")}


@pytest.fixture(scope="module")
def small_convex(small):
    return small["interpolation"].variant(torque="constant", friction="coulomb")


@pytest.fixture(scope="module")
def reference_interp(reference_problem):
    return reference_problem.variant(scheme="interpolation")


@pytest.fixture(scope="module")
def solved(small, small_convex, reference_interp):
    """{(case, solver): Solution} under interpolation."""
    cases = {"small": small["interpolation"], "convex": small_convex, "reference": reference_interp}
    return {(case, name): make_solver(name).solve(p) for case, p in cases.items() for name in SOLVERS + INTEGRATION}


# --- the row blocks ------------------------------------------------------------------------
def test_rows_blocks_of_both_schemes(small):
    col, itp = Rows.from_problem(small["collocation"]), Rows.from_problem(small["interpolation"])
    N = small["collocation"].N
    K = N - 1
    assert col.shape[0] == K and itp.shape[0] == 2 * K and col.shape[1] == itp.shape[1]
    np.testing.assert_array_equal(col.seg, np.arange(K))
    np.testing.assert_array_equal(col.pt, np.arange(K))
    np.testing.assert_array_equal(itp.seg, np.r_[np.arange(K), np.arange(K)])
    np.testing.assert_array_equal(itp.pt, np.r_[np.arange(K), np.arange(1, N)])
    A, B, G, D, _ = small["interpolation"].constraints.point_rows("behind", speed=False)
    np.testing.assert_array_equal(itp.alpha[:K], col.alpha)
    np.testing.assert_array_equal(itp.beta[K:], B[1:])
    np.testing.assert_array_equal(itp.gamma[K:], G[1:])
    assert col.fingerprint() != itp.fingerprint()
    # the behind rows differ from the ahead rows at the junctions only, and there are junctions
    Ba = small["interpolation"].constraints.point_rows("ahead", speed=False)[1]
    assert np.any(Ba[1:] != B[1:])


def test_approximated_entries_exclude_the_fixed_ends(small):
    itp = Rows.from_problem(small["interpolation"])
    N = small["interpolation"].N
    assert np.any(itp.gamma[itp.pt == N - 1] > 0) and np.any(itp.gamma[itp.pt == 0] > 0)
    assert not itp.approximated[(itp.pt == 0) | (itp.pt == N - 1)].any()
    inner = (itp.pt > 0) & (itp.pt < N - 1)
    np.testing.assert_array_equal(itp.approximated[inner], itp.gamma[inner] > 0)


def test_tangent_bound_is_taken_at_the_state_of_the_blocks_point(small):
    itp = Rows.from_problem(small["interpolation"])
    N = small["interpolation"].N
    x = np.linspace(0.0, 4.0, N)
    t0, t1 = tangent_bound(x, 1e-9, itp.pt)
    inner = (itp.pt > 0) & (itp.pt < N - 1)
    np.testing.assert_allclose(t0[inner], 0.5 * np.sqrt(x[itp.pt[inner]]))
    np.testing.assert_allclose(t1[inner], 0.5 / np.sqrt(x[itp.pt[inner]]))
    assert np.all(t0[~inner] == 0) and np.all(t1[~inner] == 0)
    # tangent: exact at x*, above sqrt elsewhere
    np.testing.assert_allclose(t0[inner] + t1[inner] * x[itp.pt[inner]], np.sqrt(x[itp.pt[inner]]))
    c0, c1 = tangent_bound(x, 1e-9)   # the collocation default: blocks 0..N-2
    np.testing.assert_array_equal(c0, t0[:N - 1])
    np.testing.assert_array_equal(c1, t1[:N - 1])


def test_nlp_data_matches_the_blocks(small):
    itp = Rows.from_problem(small["interpolation"])
    M, R = itp.shape
    K = small["interpolation"].N - 1
    data = nlp_data(itp)
    assert data["lbg"].size == data["ubg"].size == K + M * R
    assert data["p"].size == 4 * M * R + K


# --- the solutions -------------------------------------------------------------------------
@pytest.mark.parametrize("case", ("small", "convex", "reference"))
@pytest.mark.parametrize("name", SOLVERS)
def test_solutions_are_ok_and_hold_both_ends_rows(solved, small, small_convex, reference_interp, case, name):
    p = {"small": small["interpolation"], "convex": small_convex, "reference": reference_interp}[case]
    sol = solved[case, name]
    assert sol.ok, (name, sol.status, sol.reason)
    assert sol.sd[0] == 0 and sol.sd[-1] == 0 and np.all(sol.sd[1:-1] > 0) and np.isfinite(T(sol))
    near, far = both_end_residuals(p, sol.sd)
    assert near <= ROW_TOL and far <= ROW_TOL, (near, far)
    assert np.all(sol.sd <= p.sd_velocity_limit * (1 + ROW_TOL))


def integration_ok(sol):
    return sol.ok and np.isfinite(T(sol))


def xfail_integration(solved, case):
    """The integration-type solvers must have succeeded too (else the comparisons above skipped them)."""
    bad = [f"{ref}: {solved[case, ref].status} ({solved[case, ref].reason})" for ref in INTEGRATION
           if not integration_ok(solved[case, ref])]
    assert not bad, "integration-type solver failed under interpolation: " + "; ".join(bad)


@pytest.mark.parametrize("case", ("small", "convex", "reference"))
@pytest.mark.parametrize("name", INTEGRATION)
def test_integration_solvers_hold_both_ends_rows(solved, small, small_convex, reference_interp, case, name):
    p = {"small": small["interpolation"], "convex": small_convex, "reference": reference_interp}[case]
    sol = solved[case, name]
    assert integration_ok(sol), (name, sol.status, sol.reason)
    near, far = both_end_residuals(p, sol.sd)
    assert near <= ROW_TOL and far <= ROW_TOL, (near, far)


def test_convex_case_all_three_agree_and_are_not_slower_than_reachability(solved):
    Ts = {name: T(solved["convex", name]) for name in SOLVERS}
    for name in SOLVERS:
        sol = solved["convex", name]
        assert sol.exact, (name, sol.status, sol.reason)
        # optimal, unless Clarabel stops at AlmostSolved (it does on this 60-point grid): then the
        # status says feasible, and the agreement below still holds
        stalled = "AlmostSolved" in [sol.extras.get("clarabel_status")] + list(sol.extras.get("clarabel_statuses", []))
        assert sol.status == "optimal" or stalled, (name, sol.status)
        for other in SOLVERS:
            assert rel(Ts[name], Ts[other]) < 1e-6, Ts
    assert solved["convex", "socp"].extras["approximation"].startswith("none")
    for ref in INTEGRATION:
        if integration_ok(solved["convex", ref]):
            T_ref = T(solved["convex", ref])
            assert all(Ts[n] <= T_ref * (1 + 1e-4) for n in SOLVERS), (Ts, ref, T_ref)
    xfail_integration(solved, "convex")


def test_full_reference_case_agrees_with_the_integration_solvers(solved):
    T_scp, T_nlp, T_socp = (T(solved["reference", n]) for n in ("scp", "casadi", "socp"))
    assert rel(T_scp, T_nlp) < 1e-6
    assert T_scp <= T_socp * (1 + 1e-9)
    for name in ("scp", "casadi"):
        assert solved["reference", name].exact and solved["reference", name].status == "optimal"
    socp = solved["reference", "socp"]
    assert socp.status == "feasible" and not socp.exact
    for ref in INTEGRATION:
        if integration_ok(solved["reference", ref]):
            T_ref = T(solved["reference", ref])
            assert rel(T_scp, T_ref) < 1e-4 and rel(T_nlp, T_ref) < 1e-4, (T_scp, T_nlp, ref, T_ref)
    xfail_integration(solved, "reference")


def test_full_small_case(solved):
    """60 points: scp = casadi; the greedy profiles of the integration solvers are not optimal at this
    spacing (about 4e-3 slower here, 3e-3 under collocation), so they only bound T from above."""
    T_scp, T_nlp, T_socp = (T(solved["small", n]) for n in ("scp", "casadi", "socp"))
    assert rel(T_scp, T_nlp) < 1e-6 and T_scp <= T_socp * (1 + 1e-9)
    hist = np.array(solved["small", "scp"].extras["history"])
    assert solved["small", "scp"].extras["converged"] and np.all(np.diff(hist) <= 0)
    for ref in INTEGRATION:
        if integration_ok(solved["small", ref]):
            assert T_scp <= T(solved["small", ref]) * (1 + 1e-4), (ref, T(solved["small", ref]), T_scp)
    xfail_integration(solved, "small")


def test_interpolation_is_slower_than_collocation_and_the_cache_keeps_schemes_apart(small, solved):
    col = {name: make_solver(name).solve(small["collocation"]) for name in ("scp", "casadi")}
    for name in ("scp", "casadi"):
        assert col[name].ok
        # more rows: the interpolation optimum cannot be faster
        assert T(solved["small", name]) >= T(col[name]) * (1 - 1e-9)
    N = small["collocation"].N
    schemes = {key[2] for key in GRAPHS.keys() if key[0] == N}
    assert {"collocation", "interpolation"} <= schemes
    again = make_solver("socp").solve(small["interpolation"])
    assert again.extras["compiled_from_cache"]
    np.testing.assert_array_equal(again.sd, solved["small", "socp"].sd)
