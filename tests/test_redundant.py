"""A 7-joint arm end to end (xarm7 from example-robot-data on a circle): the circle geometry, the
IK of a redundant arm (one fixed lattice, so every caller gets the same q(s); ik_fixed_joint
closes a closed path), check-robot, solvers, the independent check of the problem's own branch,
compare and plot, in process at small N."""

import math

import numpy as np
import pandas as pd
import pytest

from totp_bench.cli import main
from totp_bench.evaluation.check_file import check_trajectory_file
from totp_bench.model import load_robot
from totp_bench.model.geometry import Circle
from totp_bench.model.path_file import find_path_file, load_path

CLOSED = find_path_file("xarm7_circle_closed")


@pytest.fixture(scope="module")
def xarm():
    return load_robot("xarm7")


def test_circle_geometry_closed_form():
    c, r = np.array([0.4, 0.1, 0.3]), 0.12
    n, d = np.array([0.0, 0.0, 1.0]), np.array([1.0, 0.0, 0.0])
    circle = Circle(c, r, n, d, np.eye(3))
    s = np.linspace(0.0, 1.0, 9)
    p, dp, ddp = circle.evaluate(s)
    th = 2 * np.pi * s
    np.testing.assert_allclose(p, c + r * (np.outer(np.cos(th), d) + np.outer(np.sin(th), np.cross(n, d))), atol=1e-15)
    assert circle.length == pytest.approx(2 * np.pi * r, rel=1e-15) and circle.breakpoints.size == 0
    np.testing.assert_allclose(np.linalg.norm(dp, axis=1), circle.length, rtol=1e-14)
    np.testing.assert_allclose(np.linalg.norm(ddp, axis=1), circle.length**2 / r, rtol=1e-14)
    np.testing.assert_allclose(np.einsum("ij,ij->i", dp, ddp), 0.0, atol=1e-12)   # constant speed in s


def test_redundant_ik_is_one_function_of_s(xarm):
    """However the s values are asked for (alone, among others, in another order), q is the same
    to the last bit: the continuation walks one fixed lattice."""
    path = load_path(xarm.default_path, xarm)
    s = np.array([0.123456789, 0.5, 0.9999])
    q_alone = np.array([path.evaluate(np.array([x]))[0][0] for x in s])
    q_many = path.evaluate(np.concatenate([np.linspace(0, 1, 53), s]))[0][-3:]
    q_fresh = load_path(xarm.default_path, xarm).evaluate(s[::-1])[0][::-1]
    assert np.array_equal(q_alone, q_many) and np.array_equal(q_alone, q_fresh)


def test_a_closed_path_closes_only_with_a_fixed_joint(xarm):
    """The minimum-norm rule ends the circle 5.5 deg away in joint 1 (measured); holding joint 3
    makes the IK square and the circle closes in joint space."""
    free = load_path(xarm.default_path, xarm).evaluate(np.array([0.0, 1.0]))[0]
    assert abs(math.degrees(free[1, 0] - free[0, 0])) == pytest.approx(5.54, abs=0.05)
    held = load_path(CLOSED, xarm)
    q = held.evaluate(np.linspace(0.0, 1.0, 101))[0]
    np.testing.assert_allclose(q[-1], q[0], atol=1e-9)
    assert np.all(q[:, 2] == q[0, 2])                       # joint 3 held at its seed value


def test_ik_fixed_joint_is_validated(xarm, tmp_path):
    from totp_bench.errors import PathError
    bad = tmp_path / "p.toml"
    bad.write_text(open(CLOSED).read().replace('ik_fixed_joint = "joint3"', 'ik_fixed_joint = "elbow"'))
    with pytest.raises(PathError, match="field 'ik_fixed_joint' must name a joint of xarm7"):
        load_path(bad, xarm)
    bad.write_text(open(CLOSED).read().replace('ik_fixed_joint = "joint3"', 'ik_fixed_joint = "wrist_1_joint"'))
    with pytest.raises(PathError, match="for redundant arms"):
        load_path(bad, load_robot("ur5"))


@pytest.fixture(scope="module")
def runs(tmp_path_factory):
    out = tmp_path_factory.mktemp("xarm")
    codes = {name: main(["run", "--solver", name, "--robot", "xarm7", "--points", "60", "--out", str(out / name)])
             for name in ("reachability", "casadi", "ni-like")}
    return out, codes


def test_check_robot_and_solvers_run(runs, capsys):
    out, codes = runs
    assert main(["check-robot", "--robot", "xarm7"]) == 0
    assert "joint7" in capsys.readouterr().out
    for name, code in codes.items():
        row = pd.read_csv(out / name / "summary.csv").iloc[0]
        assert row.status in ("optimal", "feasible"), (name, row.status)
        traj = pd.read_csv(out / name / "trajectory.csv", comment="#")
        assert {"q_7", "tau_7", "tau_max_7"} <= set(traj.columns)
        last = traj.iloc[-1]                                 # at rest: the holding torque, within the limit
        assert last.sdd == 0.0 and all(abs(last[f"tau_{j}"]) <= last[f"tau_max_{j}"] for j in range(1, 8))


# measured: the worst violation between the 60 collocation points of the time-optimal profile (the
# same for the three solvers: the same optimum), joint 2's torque
BETWEEN_PCT = 17.9


@pytest.mark.parametrize("name", ["reachability", "casadi", "ni-like"])
def test_the_check_follows_the_problems_branch(runs, name, capsys):
    """`check` rebuilds the path from the files alone and finds the grid points within the limits
    to 1e-6 % (the target), so it evaluates the same joint path the problem used, and between them
    the run's own violation. Its verdict is pinned: collocation imposes the limits at the 60 points
    only and the optimum rides them (bang-bang), so between points it is over by O(Delta), here
    17.9 %, far above the 0.5 % tolerance: not executable, exit 1; with --tolerance above that
    violation it is executable, exit 0."""
    out, _ = runs
    traj = out / name / "trajectory.csv"
    rep, info = check_trajectory_file(traj, robot="xarm7")
    assert info["kind"] == "grid" and rep.max_grid_violation_pct <= 1e-6, rep.grid_torque_pct
    row = pd.read_csv(out / name / "summary.csv").iloc[0]
    assert rep.max_violation_pct == pytest.approx(row.max_violation_pct, rel=1e-6)   # the run's check
    assert rep.max_violation_pct == pytest.approx(BETWEEN_PCT, abs=0.05)
    capsys.readouterr()
    assert main(["check", str(traj), "--robot", "xarm7"]) == 1 and not row.executable
    assert "executable: no (tolerance 0.5 %)" in capsys.readouterr().out
    assert main(["check", str(traj), "--robot", "xarm7", "--tolerance", str(BETWEEN_PCT + 0.5)]) == 0


def test_reachability_is_exact_against_casadi(runs):
    out, _ = runs
    T = {n: pd.read_csv(out / n / "summary.csv").iloc[0].execution_time for n in ("reachability", "casadi")}
    assert abs(T["reachability"] / T["casadi"] - 1) < 1e-7, T


def test_compare_and_plot(tmp_path):
    out = tmp_path / "cmp"
    assert main(["compare", "--solvers", "reachability,nigm", "--robot", "xarm7", "--points", "40", "--levels", "100",
                 "--out", str(out), "--quiet", "--torque-solvers", "nigm"]) == 0
    df = pd.read_csv(out / "results.csv")
    assert set(df.solver) == {"reachability", "nigm"} and df.status.isin(["optimal", "feasible"]).all()
    report = (out / "report.md").read_text()
    assert "The robot xarm7: UFACTORY xArm 7" in report and "GSK-RB03A1" not in report
    assert main(["plot", str(out), "--torque-solvers", "reachability"]) == 0
    assert any(p.name.startswith("torques_") for p in out.rglob("*.png"))
