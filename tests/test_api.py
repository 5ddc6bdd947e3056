"""The public API (totp_bench/__init__.py, api.py), the trajectory object (evaluation/timed.py), the
run folder rules and the controller-file exports (reports/export.py). Small problems: N = 60."""

import json

import numpy as np
import pandas as pd
import pytest
import yaml

import totp_bench as tb
from totp_bench.cli import main
from totp_bench.errors import TotpError

N = 60
SEED_DEG = [-15.0, 30.0, 10.0, 0.0, 45.0, -15.0]       # data/paths/gsk_rb03a1_stadium.toml
FLANGE_DOWN = [[0.0, 0.0, 1.0], [0.0, 1.0, 0.0], [-1.0, 0.0, 0.0]]


@pytest.fixture(scope="module")
def solved(tmp_path_factory):
    """reachability on the reference case at N = 60, and its run folder (json export at 250 Hz)."""
    res = tb.solve("gsk_rb03a1", solver="reachability", points=N)
    out = tmp_path_factory.mktemp("api") / "run"
    res.save(out, export_format="json", export_rate=250.0)
    return res, out


def cols(name, n=6):
    return [f"{name}_{j + 1}" for j in range(n)]


def test_public_names_and_result(solved):
    res, _ = solved
    for name in ("solve", "compare", "discrete_problem", "robot_from_urdf", "Result", "TimedTrajectory", "load_robot", "load_path", "stadium",
                 "circle", "cartesian_waypoints", "joint_waypoints"):
        assert name in dir(tb) and getattr(tb, name) is not None
    assert res.status == "optimal" and res.ok and res.check is not None
    assert res.T == pytest.approx(res.trajectory.duration, rel=1e-12)
    assert res.computation_time > 0 and res.executable in (True, False)
    with pytest.raises(AttributeError):
        tb.no_such_name
    import totp_bench.problem.models  # noqa: F401  - a subpackage import must not shadow an export
    pr = tb.discrete_problem("gsk_rb03a1", points=30, model_set="robot")   # the CLI's --model-set robot
    assert pr.N == 30 and len(pr.models) >= 1
    for bad, match in ((dict(rate=0), "rate 0"), (dict(max_rounds=0), "max_rounds"), (dict(certify=-1), "certify"),
                       (dict(headroom={"torq": 0.1}), "headroom")):
        with pytest.raises(TotpError, match=match):
            tb.solve("gsk_rb03a1", points=30, **bad)


def test_trajectory_at_grid_times_is_trajectory_csv(solved):
    """trajectory(t) at the grid times against trajectory.csv (q, qd, qdd written to 17 digits) to 1e-12."""
    res, out = solved
    df = pd.read_csv(out / "trajectory.csv", comment="#")
    tr, t = res.trajectory, df["t"].to_numpy()
    assert np.abs(tr(t) - df[cols("q")].to_numpy()).max() < 1e-12
    assert np.abs(tr(t, order=1) - df[cols("qd")].to_numpy()).max() < 1e-12
    assert np.abs(tr(t, order=2) - df[cols("qdd")].to_numpy()).max() < 1e-12 * max(1.0, np.abs(df[cols("qdd")]).max().max())
    assert tr(float(t[5])).shape == (6,) and tr(t).shape == (t.size, 6)
    with pytest.raises(ValueError, match="order"):
        tr(0.1, order=3)


def test_torque_at_controller_rate_is_the_controller_file(solved):
    res, out = solved
    c = pd.read_csv(out / "trajectory_1000hz.csv", comment="#")
    ref = c[cols("tau")].to_numpy()
    samples = res.trajectory.sample(1000.0)
    assert np.array_equal(samples.t, c["t"].to_numpy())
    scale = np.abs(ref).max()
    assert np.abs(samples.tau - ref).max() < 1e-9 * scale     # the CSV's 10 significant digits
    inner = c["t"].to_numpy()[:-1]                            # the last row is the arrival (sample's side)
    assert np.abs(res.trajectory.torque(inner) - ref[:-1]).max() < 1e-9 * scale
    assert np.abs(res.trajectory.torque_limits(inner) - c[cols("tau_max")].to_numpy()[:-1]).max() < 1e-9 * scale
    frame = res.trajectory.to_dataframe(rate=1000.0)
    assert list(frame.columns) == list(c.columns) and len(frame) == len(c)


def test_same_as_toppra_const_accel_on_a_joint_spline():
    """A kinematic case: the same joint spline and the same (s, sd) profile in toppra's
    ParametrizeConstAccel (the time law of the discrete problem) give the same q, qd, qdd at any t."""
    import toppra
    from toppra.parametrizer import ParametrizeConstAccel
    robot = tb.load_robot("gsk_rb03a1")
    W = np.radians([[0, 10, 20, 0, 30, 0], [20, 0, 10, 10, 40, 5], [30, 20, 0, 0, 20, 10], [10, 30, 15, -5, 35, 0]])
    path = tb.joint_waypoints(robot, W)
    s = np.linspace(0.0, 1.0, 41)
    sd = 0.8 + 0.5 * np.sin(3 * s)
    sd[0] = sd[-1] = 0.0
    ours = tb.TimedTrajectory(robot, path, s, sd)
    knots = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(W, axis=0), axis=1))])
    theirs = ParametrizeConstAccel(toppra.SplineInterpolator(knots / knots[-1], W, bc_type="not-a-knot"), s, sd)
    assert ours.duration == pytest.approx(theirs.duration, rel=1e-12)
    t = np.linspace(0.0, ours.duration * (1 - 1e-9), 257)
    for order in (0, 1, 2):
        assert np.abs(ours(t, order) - theirs(t, order)).max() < 1e-9, order


def test_built_path_equals_the_path_file():
    """tb.stadium with the numbers of data/paths/gsk_rb03a1_stadium.toml: the same problem, the same T."""
    robot = tb.load_robot("gsk_rb03a1")
    path = tb.stadium(robot, centre=[0.38, 0.0, 0.3], straight_length=0.2, diameter=0.1,
                      q_seed=np.radians(SEED_DEG), rotation=FLANGE_DOWN, name="stadium-100x200")
    built = tb.solve(robot, path, "reachability", points=N, check=False)
    from_file = tb.solve(robot, None, "reachability", points=N, check=False)
    assert built.T == pytest.approx(from_file.T, rel=1e-12)
    assert built.scenario["path"] == "stadium-100x200 (built in Python)"
    assert from_file.scenario["path"].endswith("gsk_rb03a1_stadium.toml")
    circle = tb.circle(robot, centre=[0.38, 0.0, 0.3], radius=0.05, q_seed=np.radians(SEED_DEG))
    same = tb.stadium(robot, centre=[0.38, 0.0, 0.3], straight_length=0.2, diameter=0.1, q_seed=np.radians(SEED_DEG),
                      rpy_deg=[0.0, 90.0, 0.0])
    assert np.abs(same.geometry.rotation - np.array(FLANGE_DOWN)).max() < 1e-15
    assert tb.solve(robot, circle, "reachability", points=N, check=False).ok
    with pytest.raises(TotpError, match="q_seed"):
        tb.circle(robot, centre=[0.38, 0.0, 0.3], radius=0.05, q_seed=[0.0, 0.0])


def test_a_waypoints_path_file_is_recorded_as_its_file(tmp_path):
    robot = tb.load_robot("gsk_rb03a1")
    f = tmp_path / "wp.toml"
    f.write_text('[path]\ntype = "joint-waypoints"\nwaypoints_deg = [[0, 10, 20, 0, 30, 0], [20, 0, 10, 10, 40, 5]]\n')
    res = tb.solve(robot, tb.load_path(f, robot), "reachability", points=30, check=False)
    assert res.scenario["path"] == str(f.resolve())
    other = tb.load_robot("ur5")
    with pytest.raises(TotpError, match="built for robot"):
        tb.solve(other, tb.circle(robot, [0.38, 0.0, 0.3], 0.05, np.radians(SEED_DEG)), points=30)


def test_compare_is_a_dataframe():
    df = tb.compare("gsk_rb03a1", solvers=["reachability", "toppra"], points=N)
    assert isinstance(df, pd.DataFrame) and list(df["solver"]) == ["reachability", "toppra"]
    assert df.loc[0, "status"] == "optimal" and df["execution_time"].dtype == float
    both = tb.compare("gsk_rb03a1", solvers="reachability", torque="constant,speed-dependent", points=30)
    assert list(both["torque"]) == ["constant", "speed-dependent"] and (both["status"] == "optimal").all()
    T_best, T_toppra = df.loc[0, "execution_time"], df.loc[1, "execution_time"]
    assert T_best * (1 - 1e-9) <= T_toppra < 1.02 * T_best     # the proven optimum is a lower bound
    with pytest.raises(TotpError, match="not among the solvers"):
        tb.compare("gsk_rb03a1", solvers=["reachability"], points=N, settings={"iql": {"levels": 10}})
    with pytest.raises(TotpError, match="levels"):
        tb.compare("gsk_rb03a1", solvers=["iql"], points=N, settings={"iql": {"levels": 10 ** 7}})


def test_json_and_yaml_exports_are_joint_trajectories(solved, tmp_path):
    res, out = solved
    msg = json.loads((out / "trajectory_250hz.json").read_text())
    assert msg["joint_names"] == res.trajectory.joint_names
    assert set(msg["points"][0]) == {"positions", "velocities", "accelerations", "effort", "time_from_start"}
    assert len(msg["points"]) == int(np.ceil(res.T * 250)) + 1
    last = msg["points"][-1]["time_from_start"]
    assert last["sec"] + last["nanosec"] * 1e-9 == pytest.approx(res.T, abs=1e-9)
    assert msg["totp_bench"]["rate_hz"] == "250" and msg["totp_bench"]["check_rate_hz"] == "1000"
    assert msg["totp_bench"]["path_file"].endswith("gsk_rb03a1_stadium.toml")
    np.testing.assert_array_equal(msg["points"][3]["positions"], res.trajectory.sample(250.0).q[3])
    res.save(tmp_path / "y", export_format="ros-yaml")
    text = (tmp_path / "y" / "trajectory_1000hz.yaml").read_text()
    assert text.startswith("# totp-bench trajectory: trajectory_msgs/JointTrajectory\n# kind: samples")
    assert yaml.load(text, Loader=yaml.CSafeLoader)["points"][7]["effort"] == pytest.approx(res.check.controller.tau[7].tolist(), rel=1e-15)
    with pytest.raises(TotpError, match="holds a run already"):
        res.save(tmp_path / "y")


def test_run_folders_are_never_overwritten_silently(tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)
    argv = ["run", "--solver", "reachability", "--points", "30", "--no-progress"]
    assert main(argv) == 0 and main(argv) == 0
    runs = tmp_path / "totp-bench-results" / "runs"
    assert (runs / "reachability" / "run.json").exists() and (runs / "reachability-2" / "run.json").exists()
    capsys.readouterr()
    assert main(argv + ["--out", str(runs / "reachability")]) == 2
    assert "holds a run already" in capsys.readouterr().err
    assert main(argv + ["--out", str(runs / "reachability"), "--overwrite", "--format", "ros-yaml",
                        "--export-rate", "100"]) == 0
    assert (runs / "reachability" / "trajectory_100hz.yaml").exists()
    assert main(argv + ["--export-rate", "0"]) == 2 and "--export-rate 0" in capsys.readouterr().err
    meta = json.loads((runs / "reachability" / "run.json").read_text())
    assert meta["scenario"]["path"].endswith("gsk_rb03a1_stadium.toml")
