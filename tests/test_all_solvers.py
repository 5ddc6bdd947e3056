"""Generated for every registered solver: a new solver is tested by being registered.

Each solver, on a small reference problem (60 uniform points, speed-dependent torque, full
friction): returns a usable status, holds the limits at the grid points by the independent
checker, is not faster than the exact continuous optimum of the same points, is deterministic,
has one source of settings, and reports an infeasible problem as status 'infeasible' naming the s.
(On this coarse grid the greedy methods, NI-like and reachability, are up to 0.4 % slower than
the optimum: the greedy-optimality condition fails; finer grids close the gap.)"""

import dataclasses
import time

import numpy as np
import pytest

from totp_bench.evaluation import check_profile
from totp_bench.evaluation.metrics import execution_time
from totp_bench.evaluation.run import solve_safely
from totp_bench.problem.scenario import Scenario, build
from totp_bench.locations import package_data
from totp_bench.solvers import REGISTRY, make_settings, make_solver, solver_name
from totp_bench.solvers.settings import template
from conftest import SHORT_PATH_IAVRL, both_end_residuals, scaled_limits

GRID_LEVELS = 100
COVER_SLACK = 0.02     # [s] wall time of a timed solve outside the computation time it reports (at most)
# settings that keep the generic checks quick for the solvers whose defaults are full reproductions
QUICK = {"iql": {"max_episodes": 20000}, "q-learning": {"max_episodes": 20000},
         "iavrl": SHORT_PATH_IAVRL}


def quick_solver(name):
    ov = dict(QUICK.get(name, {}))
    if REGISTRY[name].capabilities.grid:
        ov["levels"] = GRID_LEVELS
    return make_solver(name, {k: v for k, v in ov.items() if k in make_settings(name).__dataclass_fields__})


@pytest.fixture(scope="module")
def exact_T(small_problem):
    """A certified lower bound on the execution time of any feasible profile of the problem:
    reachability's T_lower_bound (its greedy profile's T where greedy optimality holds)."""
    sol = make_solver("reachability").solve(small_problem)
    assert sol.ok, sol.reason
    return sol.extras.get("T_lower_bound", execution_time(sol.s, sol.sd))


# each solver's tests on one worker (pytest-xdist --dist loadgroup): with a cold numba cache the
# first of them compiles the solver's kernels, and a second worker would compile them again at the
# same time (measured: a learner's kernels take 10-30 s to compile)
BY_SOLVER = [pytest.param(n, marks=pytest.mark.xdist_group(f"solver-{n}")) for n in sorted(REGISTRY)]


@pytest.mark.parametrize("name", BY_SOLVER)
def test_solver_on_the_small_reference_problem(name, small_problem, exact_T):
    solver = quick_solver(name)
    t0 = time.perf_counter()
    sol = solve_safely(solver, small_problem)
    wall = time.perf_counter() - t0
    assert sol.ok, sol.reason   # the learners too: each succeeds here within its quick budget (seed 0)
    assert sol.s.shape == sol.sd.shape == (small_problem.N,)
    assert sol.sd[0] == 0 and sol.sd[-1] == 0 and np.all(sol.sd[1:-1] > 0)
    rep = check_profile(small_problem.robot, small_problem.path, sol.s, sol.sd, small_problem.torque,
                        small_problem.friction)
    assert rep.max_grid_violation_pct < 1e-4, rep.grid_torque_pct
    assert execution_time(sol.s, sol.sd) >= exact_T * (1 - 1e-9)
    # the computation time covers the solve and no more: both parts measured, their sum within the
    # wall time of the call measured here, short of it by at most solve_safely's own set-up (a copy
    # of the problem, the per-solve caches cleared: well under a millisecond, measured) plus room
    # for a scheduler's time slice on a loaded machine; a consistency check, not a speed target
    assert sol.build_time > 0 and sol.solve_time > 0, (sol.build_time, sol.solve_time)
    assert sol.computation_time <= wall, (sol.computation_time, wall)
    assert wall - sol.computation_time <= COVER_SLACK + 0.05 * wall, (sol.computation_time, wall)


@pytest.fixture(scope="module")
def small_interp(small_problem):
    return small_problem.variant(scheme="interpolation")


@pytest.mark.parametrize("name", BY_SOLVER)
def test_solver_under_the_interpolation_scheme_holds_both_ends(name, small_interp):
    """Every solver solves the interpolation scheme: each segment's rows hold at both of its ends
    with its own acceleration (the far end with the coefficients of the segment arriving)."""
    sol = solve_safely(quick_solver(name), small_interp)
    assert sol.ok, sol.reason
    near, far = both_end_residuals(small_interp, sol.sd)
    assert near <= 1e-6 and far <= 1e-6, (near, far)
    rep = check_profile(small_interp.robot, small_interp.path, sol.s, sol.sd, small_interp.torque,
                        small_interp.friction, scheme="interpolation")
    assert rep.max_grid_violation_pct < 1e-4


@pytest.mark.parametrize("name", BY_SOLVER)
def test_solver_reports_infeasible_input(name, small_problem):
    bad = scaled_limits(small_problem, 0.05)
    sol = solve_safely(quick_solver(name), bad)
    assert sol.status == "infeasible", (sol.status, sol.reason)
    assert "s = " in sol.reason


@pytest.mark.parametrize("name", BY_SOLVER)
def test_solver_is_deterministic(name, small_problem):
    a = solve_safely(quick_solver(name), small_problem)
    b = solve_safely(quick_solver(name), small_problem)
    assert a.status == b.status
    np.testing.assert_array_equal(a.sd, b.sd)


@pytest.mark.parametrize("name", sorted(REGISTRY))
def test_settings_have_one_source(name, tmp_path):
    """The dataclass is the only source of the defaults: the settings file `totp-bench settings`
    writes from it reads back to the same settings, every setting carries its comment, and no
    settings file ships with the package that could drift from it."""
    text = template(name)
    f = tmp_path / f"{name}.toml"
    f.write_text(text)
    assert make_settings(name, settings_file_path=f) == REGISTRY[name].Settings() == make_settings(name)
    lines = [ln for ln in text.splitlines() if ln and not ln.startswith(("#", "["))]
    assert len(lines) == len(dataclasses.fields(REGISTRY[name].Settings))
    assert all(len(ln.split("#", 1)[1].strip()) >= 10 for ln in lines), "a setting without its comment"
    assert not (package_data() / "solvers").exists()
    cls = REGISTRY[name]
    assert cls.summary and cls.name == name and solver_name(cls.__module__.rsplit(".", 1)[1]) == name


# --- honest statuses: "optimal" only when proven ---------------------------------------------
@pytest.fixture(scope="module")
def puma_corners():
    """PUMA 560, 0.05 m blends, 60 uniform points: the greedy passes (ni-like, toppra,
    reachability's first pass) are 4-5 % above the optimum here."""
    return build(Scenario(robot="puma560", path="puma560_tight_blends",
                          discretisation="uniform", points=60))


@pytest.mark.parametrize("case", ["small_problem", "puma_corners"])
def test_no_solver_claims_optimal_above_another_feasible_T(case, request):
    """Every registered solver on two problems where the greedy-optimality condition fails: no
    "optimal" T is above another solver's feasible T on the same problem by more than 1e-7. Grid
    solvers are compared among themselves on their own objective: grid-dp's default optimum is the
    max return (24) of the N x M grid, so no grid solver's return may exceed it (a learner may
    well end with a lower T than the max-return path: T is not what it maximises)."""
    problem = request.getfixturevalue(case)
    by_kind = {True: {}, False: {}}
    for name in sorted(REGISTRY):
        sol = solve_safely(quick_solver(name), problem)
        if sol.ok:
            value = -float(np.sum(sol.sd)) if REGISTRY[name].capabilities.grid else execution_time(sol.s, sol.sd)
            by_kind[REGISTRY[name].capabilities.grid][name] = (sol.status, value)
    assert "reachability" in by_kind[False] and "grid-dp" in by_kind[True]
    for group in by_kind.values():
        best = min(v for _, v in group.values())
        for name, (status, v) in group.items():
            if status == "optimal":
                assert v <= best + 1e-7 * abs(best), (case, name, v, best, group)
    assert by_kind[False]["reachability"][0] == "optimal"
    if case == "puma_corners":
        assert by_kind[False]["toppra"][0] == "feasible"   # its greedy pass is 4.8 % above here
