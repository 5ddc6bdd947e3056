"""Every registered solver on each robot's default path (40 uniform points, speed-dependent
torque, full friction): a usable result that holds the limits at the grid points, never faster
than reachability's certified lower bound, and the two exact local solvers (scp, casadi) agree."""

import numpy as np
import pytest

from totp_bench.evaluation import check_profile
from totp_bench.evaluation.metrics import execution_time
from totp_bench.evaluation.run import solve_safely
from totp_bench.model.robot_file import list_robots
from totp_bench.problem.scenario import Scenario, build
from totp_bench.solvers import REGISTRY, make_settings, make_solver
from conftest import SHORT_PATH_IAVRL

QUICK = {"iql": {"max_episodes": 5000}, "q-learning": {"max_episodes": 5000},
         "iavrl": {"max_episodes": 20000, **SHORT_PATH_IAVRL}}


@pytest.fixture(scope="module", params=list_robots())
def case(request):
    pr = build(Scenario(robot=request.param, discretisation="uniform", points=40))
    ref = make_solver("reachability").solve(pr)
    assert ref.ok, ref.reason
    return pr, ref.extras.get("T_lower_bound", execution_time(ref.s, ref.sd))


def _solver(name):
    ov = dict(QUICK.get(name, {}))
    if REGISTRY[name].capabilities.grid:
        ov["levels"] = 100
    fields = make_settings(name).__dataclass_fields__
    return make_solver(name, {k: v for k, v in ov.items() if k in fields})


@pytest.mark.parametrize("name", sorted(REGISTRY))
def test_every_solver_on_every_robot(case, name):
    pr, lower = case
    sol = solve_safely(_solver(name), pr)
    assert sol.ok, sol.reason   # the learners too: each succeeds on every robot within its quick budget (seed 0)
    rep = check_profile(pr.robot, pr.path, sol.s, sol.sd, pr.torque, pr.friction)
    assert rep.max_grid_violation_pct < 1e-4, (pr.robot.name, rep.grid_torque_pct)
    assert execution_time(sol.s, sol.sd) >= lower * (1 - 1e-9)


def test_exact_local_solvers_agree_on_every_robot(case):
    pr, lower = case
    T = {n: execution_time(*(lambda s: (s.s, s.sd))(make_solver(n).solve(pr))) for n in ("scp", "casadi")}
    assert T["scp"] == pytest.approx(T["casadi"], rel=1e-4)
    assert np.isfinite(T["scp"]) and T["scp"] >= lower * (1 - 1e-9)
