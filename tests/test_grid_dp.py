"""grid-dp, the exact optimum of the learners' grid MDP (methods.md section 7), and the grid
feasibility test every grid trajectory must pass (conftest.grid_violations, used by the learners'
tests too).

The continuous optimum of the same points bounds the grid from below: on the one-joint robot
NI-like is certified optimal by `reachability` (status "optimal"), so its T is the bound. On the
uniform 60-point reference problem the greedy-optimality condition fails: reachability re-optimises
the greedy profile and certifies the optimum with a Lagrangian lower bound; NI-like (greedy) is NOT
the optimum there, grid-dp beats it from M = 400 on, and the test uses the certified bound.

The compiled kernel clips each range to the levels with a finite value, stops its scans early and
computes the ranges with a copy of `_actions.action_range` without reference counting: it must equal
the recursion written out (`plain_grid_dp`: every level of every range, `_actions.action_range`) bit
for bit, path and value."""

import itertools

import numpy as np
import pytest

from totp_bench.evaluation.metrics import execution_time
from totp_bench.problem.scenario import Scenario, build
from totp_bench.solvers import grid_dp, make_solver
from totp_bench.solvers._actions import action_range
from totp_bench.solvers._mdp import build_mdp
from conftest import ONE_JOINT, grid_violations


def solve(problem, **settings):
    return make_solver("grid-dp", settings).solve(problem)


def T(sol):
    return execution_time(sol.s, sol.sd)


@pytest.fixture(scope="module")
def one_joint_problem(one_joint_robot):
    return build(Scenario(robot=str(ONE_JOINT), discretisation="uniform", points=60), robot=one_joint_robot)


@pytest.mark.parametrize("points, M", [(6, 12), (8, 8)])
def test_grid_dp_equals_brute_force(points, M):
    # the first points of a uniform grid (a whole loop has 9 forced points: junctions, reversals)
    p = build(Scenario(discretisation="uniform", points=60)).head(points)
    mdp = build_mdp(p, M, "none")
    ranges = {(k, i): action_range(k, i, mdp.s, mdp.delta, M, mdp.args) for k in range(points - 1) for i in range(M + 1)}

    def paths(k, i):
        if k == points - 1:
            yield (i,)
            return
        lo, hi = ranges[k, i]
        for j in range(lo, hi + 1):
            for rest in paths(k + 1, j):
                yield (i,) + rest

    every = [np.array(L) for L in paths(0, 0)]
    assert every
    best_G = max(L.sum() for L in every) * mdp.delta
    best_T = min(execution_time(p.s, L * mdp.delta) for L in every)
    assert solve(p, levels=M).sd.sum() == pytest.approx(best_G, rel=1e-12)
    assert T(solve(p, levels=M, objective="time")) == pytest.approx(best_T, rel=1e-12)


def plain_grid_dp(mdp, minimise_time):
    """grid_dp_kernel's recursion as written, in Python: (level path, value)."""
    s, delta, M, T, kT, N = mdp.s, mdp.delta, mdp.M, mdp.T, mdp.kT, mdp.s.size
    V = np.full((N, M + 1), -np.inf)
    nxt = np.full((N, M + 1), -1)
    W = np.zeros(N)
    for k in range(N - 2, kT - 1, -1):
        W[k] = W[k + 1] + (-2.0 * (s[k + 1] - s[k]) / ((T[k] + T[k + 1]) * delta) if minimise_time else T[k] * delta)
    for k in range(N - 2, -1, -1):
        dk = s[k + 1] - s[k]
        t1 = T[k + 1] if k + 1 >= kT else -1
        for i in range(0 if k == 0 else 1, 1 if k == 0 else M + 1):
            if k >= kT and i == T[k]:
                V[k, i] = W[k]
                continue
            jlo, jhi = action_range(k, i, s, delta, M, mdp.args)
            bv, bj = -np.inf, -1
            hit = jlo <= t1 <= jhi
            if hit:                                   # reaching T: valued W, first, so preferred on a tie
                bv, bj = W[k + 1] - (2.0 * dk / ((i + t1) * delta) if minimise_time else 0.0), t1
            for j in range(jlo, jhi + 1):
                if hit and (j == t1 or (k >= kT and (i < T[k]) == (j > t1))):
                    continue                          # reaches or crosses T
                v = V[k + 1, j]
                if minimise_time and v > -np.inf:
                    v -= 2.0 * dk / ((i + j) * delta)
                if v > bv:
                    bv, bj = v, j
            if bj >= 0:
                V[k, i] = bv + (0.0 if minimise_time else i * delta)
                nxt[k, i] = bj
    L = np.zeros(N, np.int64)
    if V[0, 0] == -np.inf:
        return L[:0], -np.inf
    k = 0
    while k < N - 1 and not (k >= kT and L[k] == T[k]):
        L[k + 1] = nxt[k, L[k]]
        k += 1
    L[k:] = T[k:]
    return L, V[0, 0]


@pytest.mark.parametrize("scenario, terminal", [
    (dict(), "none"),                                            # the reference problem
    (dict(discretisation="uniform", points=60), "braking"),
    (dict(discretisation="uniform", points=60, scheme="interpolation"), "prior"),
    (dict(discretisation="uniform", points=60, torque="constant"), "prior"),     # kT = 0: hits and crossings
    (dict(discretisation="uniform", points=60, torque="constant"), "braking")])
def test_grid_dp_equals_the_recursion_bit_for_bit(scenario, terminal):
    p = build(Scenario(**scenario))
    mdp = build_mdp(p, 100, terminal)
    for minimise_time in (False, True):
        L, value = grid_dp.grid_dp_kernel(mdp.s, mdp.delta, mdp.M, mdp.args, mdp.T, mdp.kT, minimise_time)
        L_plain, value_plain = plain_grid_dp(mdp, minimise_time)
        assert value == value_plain and np.array_equal(L, L_plain)


def test_grid_dp_path_passes_the_grid_feasibility_test(small_problem):
    for objective in ("return", "time"):
        sol = solve(small_problem, levels=100, objective=objective)
        assert sol.status == "optimal"
        assert grid_violations(small_problem, sol.sd, 100) == []


def test_grid_dp_dominates_nigm_and_its_objectives_are_consistent(small_problem):
    for M in (50, 100):
        best_G, best_T = solve(small_problem, levels=M), solve(small_problem, levels=M, objective="time")
        nigm = make_solver("nigm", {"levels": M}).solve(small_problem)
        assert best_G.sd.sum() >= nigm.sd.sum() - 1e-9 and T(best_T) <= T(nigm) + 1e-12
        assert best_G.sd.sum() >= best_T.sd.sum() - 1e-9 and T(best_T) <= T(best_G) + 1e-12


def test_a_terminal_set_only_restricts_the_grid(small_problem):
    free = solve(small_problem, levels=100).sd.sum()
    for terminal in ("prior", "braking"):
        sol = solve(small_problem, levels=100, terminal=terminal)
        assert sol.sd.sum() <= free + 1e-9
        assert grid_violations(small_problem, sol.sd, 100) == []


def test_grid_dp_is_never_faster_than_the_certified_optimum(one_joint_problem):
    exact = make_solver("reachability").solve(one_joint_problem)
    assert exact.status == "optimal"
    T_opt = T(make_solver("ni-like").solve(one_joint_problem))
    assert T(exact) == pytest.approx(T_opt, rel=1e-9)
    times = [T(solve(one_joint_problem, levels=M, objective="time")) for M in (100, 200, 400, 2000)]
    assert all(t >= T_opt * (1 - 1e-12) for t in times)
    assert all(a > b for a, b in itertools.pairwise(times))
    assert times[-1] < 1.04 * T_opt


def test_grid_dp_approaches_the_continuous_optimum(small_problem):
    bound = make_solver("reachability").solve(small_problem)
    assert bound.status == "optimal" and "greedy_T" in bound.extras, bound.reason   # the greedy pass alone is not optimal here
    T_lower, T_ni = bound.extras["T_lower_bound"], T(make_solver("ni-like").solve(small_problem))
    assert T_lower < T_ni
    times = [T(solve(small_problem, levels=M, objective="time")) for M in (50, 100, 200, 400)]
    assert all(t >= T_lower for t in times)
    assert all(a > b for a, b in itertools.pairwise(times))
    assert times[0] > 1.01 * T_ni and times[-1] < T_ni   # NI-like is beaten: not the optimum here


def test_grid_dp_reports_bad_settings(small_problem):
    """A bad value is refused where settings are made (--set, settings files), naming it; settings
    built in Python are refused by the solve, with the same words."""
    from totp_bench.errors import SettingsError
    from totp_bench.solvers import solver_class
    for bad in ({"objective": "speed"}, {"levels": 1}, {"terminal": "somewhere"}):
        key = next(iter(bad))
        with pytest.raises(SettingsError, match=f"setting {key} = "):
            make_solver("grid-dp", bad)
        cls = solver_class("grid-dp")
        sol = cls(cls.Settings(**bad)).solve(small_problem)
        assert sol.status == "failed" and f"setting {key} = " in sol.reason, sol.reason
