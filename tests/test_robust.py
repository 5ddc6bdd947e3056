"""Headroom and robust planning (issue 21, item 2): the rows of every model of a model set in the
one rows object (problem/constraints.py), the limits lowered by the headroom, and the checks
against the true limits of every model."""

import numpy as np
import pytest

from totp_bench.errors import ProblemError
from totp_bench.evaluation.checker import check_profile, check_solution
from totp_bench.evaluation.run import run
from totp_bench.model.plant_file import robot_model_set
from totp_bench.model.plants import plants
from totp_bench.problem.models import Headroom
from totp_bench.problem.problem import build_problem
from totp_bench.problem.profile import execution_time
from totp_bench.problem.scenario import Scenario, build
from totp_bench.solvers import make_solver

SOLVERS = ("reachability", "ni-like", "toppra", "socp")   # casadi is held to the same rows by test_all_solvers


@pytest.fixture(scope="module")
def nominal():
    return build(Scenario(discretisation="uniform", points=40))


@pytest.fixture(scope="module")
def model_set(nominal):
    return plants(nominal.robot, robot_model_set(nominal.robot))


@pytest.fixture(scope="module")
def robust(nominal, model_set):
    return build_problem(nominal.robot, nominal.path, nominal.disc, models=tuple(model_set))


def worst_grid(problem, sol, robots):
    return max(check_profile(r, problem.path, sol.s, sol.sd, problem.torque, problem.friction).max_grid_violation_pct
               for r in robots)


def test_the_rows_of_every_model_are_stacked(nominal, robust, model_set):
    """Each further model adds its torque rows (labelled @model) and its joints in KernelArgs; the
    nominal rows come first, unchanged."""
    K = 1 + len(model_set)
    assert robust.kernel_args.m.shape == (nominal.N, K * nominal.n)
    a, b = nominal.constraints.point_rows(), robust.constraints.point_rows()
    R = len(a[4])
    assert b[4][:R] == a[4] and all(np.array_equal(x, y[:, :R]) for x, y in zip(a[:4], b[:4]))
    assert {lab.split("@")[1] for lab in b[4][R:]} == {p.name for p in model_set}
    np.testing.assert_array_equal(robust.kernel_args.m[:, nominal.n:2 * nominal.n],
                                  build_problem(model_set[0], nominal.path, nominal.disc).m)


@pytest.mark.parametrize("name", SOLVERS)
def test_a_robust_plan_holds_every_model_at_its_grid_points(name, nominal, robust, model_set):
    """The nominal plan violates the heavier payload's limits at the grid points; the robust plan
    of every solver holds every model's, and is slower than the nominal one."""
    robots = [nominal.robot, *model_set]
    plain = make_solver(name).solve(nominal)
    sol = make_solver(name).solve(robust)
    assert sol.ok, sol.reason
    assert worst_grid(nominal, plain, robots) > 1.0            # the heavier payload is over its limits
    assert worst_grid(robust, sol, robots) < 1e-4
    assert execution_time(sol.s, sol.sd) > execution_time(plain.s, plain.sd) * 1.001


def test_the_reachability_optimum_of_a_model_set_is_the_slowest_of_its_models(nominal, robust, model_set):
    """The robust optimum is at least the optimum of each model alone (its feasible set is the
    intersection)."""
    T_rob = execution_time(*(lambda s: (s.s, s.sd))(make_solver("reachability").solve(robust)))
    for r in model_set:
        alone = make_solver("reachability").solve(build_problem(r, nominal.path, nominal.disc))
        assert T_rob >= execution_time(alone.s, alone.sd) * (1 - 1e-9)


def test_certify_checks_every_model(nominal, model_set):
    """Under --certify the check holds on every model between the points too (per_model), and the
    refined problem keeps the model set."""
    pr = build_problem(nominal.robot, nominal.path, nominal.disc, scheme="interpolation", models=tuple(model_set))
    res = run(pr, make_solver("reachability"), certify=0.5)
    assert res.certification.certified
    assert set(res.check.per_model) == {nominal.robot.name, *(r.name for r in model_set)}
    assert max(res.check.per_model.values()) <= 0.5
    assert len(res.problem.models) == len(model_set)
    rep = check_solution(res.problem, res.solution)
    for r in model_set:   # recomputed independently for each model
        assert check_profile(r, pr.path, res.solution.s, res.solution.sd, pr.torque, pr.friction,
                             scheme="interpolation").max_any_pct <= rep.max_any_pct + 1e-12


def test_headroom_lowers_the_planning_limits_and_the_check_uses_the_true_ones(nominal):
    """Planned on torque curves 10 % lower, the profile's torque stays within 90 % of the true
    limit at its grid points, T grows with the headroom, and the checker reports against the true
    limits (no violation)."""
    Ts = []
    for f in (0.0, 0.05, 0.1, 0.2):
        pr = build_problem(nominal.robot, nominal.path, nominal.disc, headroom=(f, f / 2))
        sol = make_solver("reachability").solve(pr)
        Ts.append(execution_time(sol.s, sol.sd))
        if f == 0.1:
            rep = check_profile(nominal.robot, pr.path, sol.s, sol.sd, pr.torque, pr.friction, keep_samples=False)
            assert rep.max_grid_violation_pct < 1e-6
            u = np.diff(sol.sd**2) / (2 * np.diff(sol.s))
            k = np.arange(pr.N - 1)
            tau = pr.torque_at(k, sol.sd[:-1, None], u[:, None])
            lim = np.array([pr.robot.torque_limits(np.abs(pr.qp[i]) * sol.sd[i], pr.torque) for i in k])
            assert np.max(np.abs(tau) / lim) <= 0.9 * (1 + 1e-7)
            assert np.max(np.abs(pr.qp) * sol.sd[:, None] / nominal.vmax) <= 0.95 * (1 + 1e-7)
    assert all(b > a for a, b in zip(Ts, Ts[1:]))


@pytest.mark.parametrize("text, why", [("torque=1.2", "a fraction"), ("torque=-0.1", "a fraction"),
                                       ("bogus", "give torque=F"), ("torque=x", "not a number"),
                                       ("torque=0.1,torque=0.2", "give torque=F")])
def test_bad_headroom_is_one_line_naming_the_option(text, why):
    with pytest.raises(ProblemError, match=why) as exc:
        Headroom.parse(text)
    assert "--headroom" in str(exc.value) and "\n" not in str(exc.value)


def test_a_model_set_with_other_joints_is_refused(nominal):
    from totp_bench.model import load_robot
    with pytest.raises(ProblemError, match="share the joints"):
        build_problem(nominal.robot, nominal.path, nominal.disc, models=(load_robot("ur5"),))


def test_the_head_of_a_robust_problem_is_robust(robust, model_set):
    """The warm-up's problem (head) keeps the model set, cut to its points: its rows and MVC exist
    and a solve of it is a Solution (a head that kept the full models' arrays raised)."""
    head = robust.head(12)
    assert len(head.models) == len(model_set) and all(mc.m.shape == (12, robust.n) for mc in head.models)
    assert head.kernel_args.m.shape == (12, robust.n * (1 + len(model_set))) and head.mvc.shape == (12,)
    assert make_solver("socp").solve(head).ok
